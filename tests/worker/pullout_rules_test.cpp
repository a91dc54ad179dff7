// The pull-out's own rules in the solid model (docs/model.md, "The pull-out"): the lift goes on
// in strokes until the object is off the table, the slip clock runs on the signed load, the
// pull speed ramps up over slip_mm / 2 of travel; and the wedge law holds whatever the stroke
// cap. Each expected value comes from the rule as documented, not from a previous run.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "bundled_designs.hpp"
#include "common/scenario.hpp"
#include "worker/simulate.hpp"

namespace gripfarm {
namespace {

using test::solid_bundled;

/// prism45 at mu 1.3 (> tan 45°, so its faces can hold): a stiff design the first 3 mm stroke
/// lifts off the table, and a soft one that presses the prism into the table and needs seven.
const std::string kStiff =
    "6.320107559863418,2.034372459092657,12.407048477169196,3.739895641391197,"
    "3.240634683655192,3.8473938239187704,18.965416058883463,3.604830637663381";
const std::string kSoft =
    "6.899203110763841,3.706607932017743,12.673812213222233,3.614393784970533,"
    "8.307446940163729,3.603307771449892,24.989289429170892,12.027413587242348";
const std::string kSticky = "object.mu=1.3";

EvalResult prism45(const std::string& genes, std::vector<std::string> overrides = {}) {
  overrides.insert(overrides.begin(), kSticky);
  return simulate_gripper(solid_bundled("prism45", overrides), Genes::parse_csv(genes));
}

/// The wedge law: faces inclined at 45° hold N_peak·(mu·cos θ − sin θ) at the peak.
double wedge_law(const EvalResult& r, double mu) {
  const double theta = std::numbers::pi / 4;
  return r.pullout.peak_normal_n * (mu * std::cos(theta) - std::sin(theta));
}

TEST(PulloutRules, TheSoftPrismGripHoldsTheWedgeLawWhateverTheStrokeCap) {
  for (const char* cap : {"20", "30", "40"}) {
    const EvalResult r = prism45(kSoft, {std::string("pullout.max_lift_mm=") + cap});
    ASSERT_EQ(r.reason, Reason::kNone) << cap << ": " << reason_code(r.reason);
    ASSERT_GT(r.f_hold_n, 0) << cap;
    EXPECT_NEAR(r.f_hold_n / wedge_law(r, 1.3), 1.0, 0.05) << "max_lift_mm " << cap;
  }
}

TEST(PulloutRules, TheLiftGoesOnInStrokesUntilTheObjectLeavesTheTable) {
  const Scenario s = solid_bundled("prism45", {kSticky});
  // The stiff grip carries the prism after one stroke: E rose exactly lift_mm.
  const EvalResult stiff = prism45(kStiff);
  EXPECT_TRUE(stiff.pullout.lifted);
  EXPECT_DOUBLE_EQ(stiff.pullout.lift_mm, s.pullout.lift_mm);
  // The soft one needs more: a whole number of strokes, more than one, within the cap.
  const EvalResult soft = prism45(kSoft);
  EXPECT_TRUE(soft.pullout.lifted);
  const double strokes = soft.pullout.lift_mm / s.pullout.lift_mm;
  EXPECT_GT(strokes, 1.5);
  EXPECT_NEAR(strokes, std::round(strokes), 1e-9);
  EXPECT_LE(soft.pullout.lift_mm, s.pullout.max_lift_mm);
  // With a cap between two strokes the last stroke is cut to it, and the prism stays down.
  const EvalResult capped = prism45(kSoft, {"pullout.max_lift_mm=4.5"});
  EXPECT_DOUBLE_EQ(capped.pullout.lift_mm, 4.5);
  EXPECT_FALSE(capped.pullout.lifted);
}

TEST(PulloutRules, ALoadStillRisingFromBelowZeroIsNotASlip) {
  // Capped at one stroke, the soft grip still presses the prism down when the pull begins: its
  // load starts negative and rises through zero. Counted on the signed load the pull goes on to
  // the real peak, the wedge law's; a clock that counted only positive loads would end it after
  // slip_mm with F_hold 0.
  const EvalResult r = prism45(kSoft, {"pullout.max_lift_mm=3"});
  ASSERT_FALSE(r.pullout.lifted);
  ASSERT_EQ(r.reason, Reason::kNone) << reason_code(r.reason);
  EXPECT_NEAR(r.f_hold_n / wedge_law(r, 1.3), 1.0, 0.05);
  EXPECT_GT(r.pullout.peak_travel_mm, solid_bundled("prism45").pullout.slip_mm);
}

TEST(PulloutRules, ThePullEndsSlipMmAfterTheLastRiseOfTheLoad) {
  const Scenario s = solid_bundled("prism45", {kSticky});
  const double step_mm = s.pullout.pull_speed_mm_s * s.simulation.time_step_s;
  for (const std::string& genes : {kStiff, kSoft}) {
    const EvalResult r = prism45(genes);
    ASSERT_EQ(r.pullout.end, "slip");
    const double since_rise = r.pullout.travel_mm - r.pullout.last_rise_mm;
    EXPECT_GT(since_rise, s.pullout.slip_mm);
    EXPECT_LE(since_rise, s.pullout.slip_mm + step_mm + 1e-9);
    EXPECT_LE(r.pullout.peak_travel_mm, r.pullout.travel_mm - s.pullout.slip_mm + 1e-9);
  }
}

TEST(PulloutRules, ThePullSpeedRampsUpOverHalfOfSlipMm) {
  // Pull steps k = 1..K of h at v·(1 − cos(π (t + h/2) / ramp))/2 while t + h <= ramp
  // (ramp = slip_mm / v), then at v: the travel after K steps, summed as the rule says, is
  // about v·h·(K − N/2) with N = ramp / h (the ramp's midpoint sum is half its steps).
  const Scenario s = solid_bundled("prism45", {kSticky});
  std::vector<TraceFrame> frames;
  const EvalResult r = simulate_gripper(s, Genes::parse_csv(kStiff),
                                        [&](const TraceFrame& f) { frames.push_back(f); }, 1);
  int pull_steps = 0;
  for (const TraceFrame& f : frames) pull_steps += f.phase == "pull" ? 1 : 0;
  const double v = s.pullout.pull_speed_mm_s, h = s.simulation.time_step_s;
  const double ramp_steps = s.pullout.slip_mm / v / h;
  ASSERT_GT(pull_steps, ramp_steps);
  const double ramp = s.pullout.slip_mm / v;
  double t = 0, travel = 0;
  for (int k = 0; k < pull_steps; ++k) {
    travel += (t + h <= ramp ? v * (1 - std::cos(std::numbers::pi * (t + h / 2) / ramp)) / 2 : v) * h;
    t += h;
  }
  EXPECT_NEAR(r.pullout.travel_mm, travel, 1e-9);
  EXPECT_NEAR(travel, v * h * (pull_steps - ramp_steps / 2), 0.01 * v * h);
}

}  // namespace
}  // namespace gripfarm
