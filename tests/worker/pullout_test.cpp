// The pull-out test against hand calculation: Coulomb friction on a pinch, a hook explained by
// beam theory, a cap that holds nothing, and the properties F_hold must have (independent of the
// object's mass, never lowered by friction, converged in step and pull speed, the same as one
// mirrored half and as the full model). Bit-identical output, pull-out included: simulate_test.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include "common/gripper_geometry.hpp"
#include "common/scenario.hpp"
#include "tests/worker/bundled_designs.hpp"
#include "worker/simulate.hpp"

namespace gripfarm {
namespace {

using test::bundled;
using test::simulate_example;
using test::simulate_genes;

/// Every bundled scenario whose example holds (prism45 cannot be held: docs/model.md).
const std::vector<std::string> kHolding{"cylinder", "sphere", "prism30",
                                        "prism15",  "box",    "polygon"};

// ---- physics against hand calculation -------------------------------------------------------

TEST(Pullout, APinchOnTheBoxSidesHoldsMuTimesTheNormalForce) {
  // Designs from a random search over the box bounds whose tips touch only the vertical sides.
  // Sliding along a vertical side, friction is the only upward force: F_hold = mu * sum(F_n).
  for (const char* genes : {"4.2890,4.3685,10.7103,3.7199,5.6575,4.8824,7.7592,9.7884",
                            "2.8571,2.9739,10.4998,3.6241,6.7104,4.8768,23.9065,0.0623",
                            "4.5194,3.5680,10.1887,4.7408,6.1085,2.9721,19.0945,43.7044"}) {
    const Scenario s = bundled("box");
    const EvalResult r = simulate_gripper(s, Genes::parse_csv(genes));
    ASSERT_FALSE(r.penalised) << genes << ": " << reason_code(r.reason);
    double n_left = 0, n_right = 0;
    for (const ContactReport& c : r.contacts) {
      EXPECT_NEAR(c.normal[1], 0, 1e-9) << genes << ": a contact off the vertical sides";
      (c.side == "left" ? n_left : n_right) += c.normal_force_n;
    }
    EXPECT_DOUBLE_EQ(n_left, n_right);
    // At the peak, no normal force pushes up: all of the load is friction, at its limit.
    EXPECT_NEAR(r.pullout.peak_normal_up_n, 0, 1e-6 * r.f_hold_n);
    EXPECT_NEAR(r.f_hold_n, s.object.mu * r.pullout.peak_normal_n, 0.02 * r.f_hold_n) << genes;
    // With the normal force of the final (held) state: F_hold = 2 mu N within 5 %. (The pull's
    // friction bends the tips and moves their normal force by up to 30 % for other designs.)
    EXPECT_NEAR(r.f_hold_n, 2 * s.object.mu * n_right, 0.05 * r.f_hold_n) << genes;
  }
}

TEST(Pullout, TheCapTheThesisFormulaPrefersHoldsNothing) {
  // The best design of `gripfarm run --set fitness.kind="thesis"` on the cylinder (seed 1): a
  // narrow cap pressing on the upper shoulders. The thesis' formula calls it a lift (0.05); the
  // pull-out finds that it holds nothing.
  const std::string cap =
      "0.944,5.0,7.28,5.0,5.598618125729541,4.949551373659894,22.057739803507964,"
      "0.5003399259499763";
  const EvalResult r = simulate_genes("cylinder", cap);
  ASSERT_TRUE(r.pullout.done);
  for (const ContactReport& c : r.contacts) {
    EXPECT_GT(c.position_mm[1], 23.6) << "a contact below the cylinder's centre";
    EXPECT_LT(c.normal[1], 0) << "a contact that pushes the object up";
  }
  EXPECT_LT(r.thesis_fitness, 0.1);
  EXPECT_LT(r.f_hold_n, 0.001 * r.f_weight_n);
  EXPECT_EQ(r.reason, Reason::kNoGrip);
  EXPECT_FALSE(r.lift);
  EXPECT_FALSE(r.holds_2d);
  const EvalResult thesis = simulate_genes("cylinder", cap, {"fitness.kind=thesis"});
  EXPECT_TRUE(thesis.lift);
  EXPECT_EQ(thesis.fitness, r.thesis_fitness);
}

/// Flexibility matrix (m/N) of the right half's centre line at its tip end, clamped where the
/// held middle element ends: Euler-Bernoulli bending only, C_ij = ∫ m_i m_j / EI ds with m_i
/// the moment of a unit force along axis i at the tip end. Each straight run is integrated by
/// Simpson's rule, exact for its quadratic integrand.
std::array<double, 3> tip_flexibility(const Scenario& s, const Genes& g) {
  const HalfLayout rest = right_half_layout(g, s.elements, 0.0);
  const Vec2 p = rest.elements.back().end * 1e-3;
  double cxx = 0, cxy = 0, cyy = 0;
  for (const ElementLayout& el : rest.elements) {
    const double w = el.width_mm * 1e-3, h = s.material.thickness_mm * 1e-3;
    const double ei = s.material.youngs_modulus_pa * h * w * w * w / 12;
    const Vec2 a = el.start * 1e-3, b = el.end * 1e-3;
    const double len = (b - a).norm();
    for (int k = 0; k <= 2; ++k) {
      const Vec2 r = a + (b - a) * (k / 2.0);
      const double mx = -(p.y() - r.y()), my = p.x() - r.x();
      const double weight = (k == 1 ? 4.0 : 1.0) * len / 6 / ei;
      cxx += weight * mx * mx;
      cxy += weight * mx * my;
      cyy += weight * my * my;
    }
  }
  return {cxx, cxy, cyy};
}

TEST(Pullout, AHookUnderTheCylinderHoldsWhatTheBeamsBendingStiffnessPredicts) {
  // Straight-down beams (alpha = 0) and horizontal tips (beta = alpha) whose end discs reach
  // 1.1 mm inside the cylinder's widest chord; slender beams (w2 = 2), stiff tips and top beam.
  // No friction and no gravity, so only bending holds: pulled down, the object's lower half
  // pushes the tip ends outwards and down. With the tip end's flexibility C (beam theory) and
  // the contact at angle theta below the centre, rho = R + w3/2 from it, the normal force is
  // F_n = (rho cos(theta) - x0) / (C_xx cos(theta) + C_xy sin(theta)) and both tips carry
  // L = -2 F_n sin(theta); F_hold is the largest L as theta rises to 0.
  const std::vector<std::string> frictionless{"object.mu=0", "environment.gravity_m_s2=0"};
  const Scenario s = bundled("cylinder", frictionless);
  const Genes g = Genes::parse_csv("12,5,8,2,1.6666666666666667,5,0,0");
  const EvalResult r = simulate_gripper(s, g);
  ASSERT_FALSE(r.penalised) << reason_code(r.reason);
  for (const ContactReport& c : r.contacts) EXPECT_LT(c.position_mm[1], 23.6) << "not a hook";

  const auto [cxx, cxy, cyy] = tip_flexibility(s, g);
  const HalfLayout rest = right_half_layout(g, s.elements, 0.0);
  const double x0 = rest.elements.back().end.x() * 1e-3;
  const double rho = (s.object.radius_mm + g.w3_mm / 2) * 1e-3;
  double predicted = 0;
  for (double theta = -std::acos(x0 / rho); theta < 0; theta += 1e-5) {
    const double fn =
        (rho * std::cos(theta) - x0) / (cxx * std::cos(theta) + cxy * std::sin(theta));
    predicted = std::max(predicted, -2 * fn * std::sin(theta));
  }
  ASSERT_GT(predicted, 0);
  EXPECT_NEAR(r.f_hold_n / predicted, 1.0, 0.10)
      << "simulated " << r.f_hold_n << " N, beam theory " << predicted << " N";
  EXPECT_NEAR(r.pullout.peak_normal_up_n, r.f_hold_n, 1e-9) << "frictionless: all normal force";
}

// ---- properties -------------------------------------------------------------------------------

TEST(Pullout, EveryBundledExampleHoldsSomethingAndLiftsWhereItHoldsItsWeight) {
  for (const std::string& name : kHolding) {
    const EvalResult r = simulate_example(name);
    EXPECT_FALSE(r.penalised) << name << ": " << reason_code(r.reason);
    EXPECT_EQ(r.lift, r.f_hold_n >= r.f_weight_n) << name;  // lift_safety 1
    EXPECT_DOUBLE_EQ(r.fitness, r.f_weight_n / r.f_hold_n) << name;
    EXPECT_DOUBLE_EQ(r.safety_factor, r.f_hold_n / r.f_weight_n) << name;
    EXPECT_EQ(r.holds_2d, r.f_hold_n >= r.f_weight_n) << name;
  }
}

TEST(Pullout, HoldingForceDoesNotDependOnTheObjectsMass) {
  for (const std::string& name : kHolding) {
    const Scenario s = bundled(name);
    const double m = s.object.mass_g;
    const EvalResult light = simulate_example(name, {"object.mass_g=" + std::to_string(m / 2)});
    const EvalResult heavy = simulate_example(name, {"object.mass_g=" + std::to_string(m * 2)});
    EXPECT_NEAR(heavy.f_hold_n / light.f_hold_n, 1.0, 0.01) << name;
    EXPECT_NEAR(heavy.fitness / light.fitness, 4.0, 0.04) << name;
  }
}

TEST(Pullout, MoreFrictionNeverLowersTheHoldingForce) {
  for (const char* name : {"cylinder", "box", "prism15"}) {
    double previous = 0;
    for (const char* mu : {"0", "0.2", "0.5", "0.72", "1.0"}) {
      // Without friction the pinches score no_contact and never reach the pull-out: F_hold 0.
      const EvalResult r = simulate_example(name, {std::string("object.mu=") + mu});
      EXPECT_GE(r.f_hold_n, previous * (1 - 1e-3)) << name << " mu " << mu;
      previous = r.f_hold_n;
    }
  }
}

TEST(Pullout, HalvingTheTimeStepOrThePullSpeedChangesEachExampleByUnderThreePercent) {
  for (const std::string& name : kHolding) {
    const Scenario s = bundled(name);
    const double f = simulate_gripper(s, test::thesis_example_genes(s.name)).f_hold_n;
    const double h = s.simulation.time_step_s, v = s.pullout.pull_speed_mm_s;
    const double fine_step =
        simulate_example(name, {"simulation.time_step_s=" + std::to_string(h / 2)}).f_hold_n;
    const double slow_pull =
        simulate_example(name, {"pullout.pull_speed_mm_s=" + std::to_string(v / 2)}).f_hold_n;
    EXPECT_NEAR(fine_step / f, 1.0, 0.03) << name << ": half the time step";
    EXPECT_NEAR(slow_pull / f, 1.0, 0.03) << name << ": half the pull speed";
  }
}

TEST(Pullout, OneMirroredHalfGivesTheSameHoldingForceAsTheFullModel) {
  // In the full model the object may also move sideways and turn; for these symmetric designs
  // it stays within 1e-8 mm and 1e-8 deg. What differs is rounding in the larger constraint
  // system, which the cylinder's undamped hook (its beams pressed on the cylinder) carries to
  // 1.1e-4 of F_hold (docs/model.md).
  for (const auto& [name, tolerance] : std::vector<std::pair<std::string, double>>{
           {"box", 1e-6}, {"prism15", 1e-6}, {"cylinder", 2e-4}}) {
    const EvalResult half = simulate_example(name);
    const EvalResult full = simulate_example(name, {"simulation.use_symmetry=false"});
    ASSERT_GT(half.f_hold_n, 0) << name;
    EXPECT_NEAR(full.f_hold_n / half.f_hold_n, 1.0, tolerance) << name;
  }
}

TEST(Pullout, TheThesisKindScoresTheThesisFormulaAndStillReportsTheHoldingForce) {
  const EvalResult holding = simulate_example("box");
  const EvalResult thesis = simulate_example("box", {"fitness.kind=thesis"});
  EXPECT_EQ(thesis.fitness, thesis.f_weight_n / thesis.f_support_n);
  EXPECT_EQ(thesis.fitness, holding.thesis_fitness);
  EXPECT_EQ(thesis.f_hold_n, holding.f_hold_n);
  EXPECT_EQ(thesis.lift, thesis.fitness <= 16);
}

TEST(Pullout, ADesignThatHoldsNothingIsNoGripGradedByHowLowItsTipsReach) {
  // The cap above, and the same cap 3 mm lower (a longer vertical beam): both hold nothing and
  // score no_grip + y / (y + object height), y the lowest tip end's height.
  const std::string high =
      "0.944,5.0,7.28,5.0,5.598618125729541,4.949551373659894,22.057739803507964,0.5";
  const EvalResult r = simulate_genes("cylinder", high);
  ASSERT_EQ(r.reason, Reason::kNoGrip);
  const double y = std::min(r.tip_left_mm[1], r.tip_right_mm[1]);
  EXPECT_NEAR(r.fitness, 60 + y / (y + 47.2), 1e-12);
  const EvalResult custom = simulate_genes("cylinder", high, {"penalties.no_grip=10"});
  EXPECT_NEAR(custom.fitness, 10 + y / (y + 47.2), 1e-12);
}

TEST(Pullout, AForceLimitedRobotStopsTheDescentWhereItWouldPushHarder) {
  // The cap above presses on the cylinder: the robot pushes it down during the descent.
  const std::string cap =
      "0.944,5.0,7.28,5.0,5.598618125729541,4.949551373659894,22.057739803507964,0.5";
  const EvalResult free = simulate_genes("cylinder", cap);
  const double push = free.peak_push_n;
  ASSERT_GT(push, 1.0) << "the cap must press on the object";
  // A limit 1 % above the largest push changes nothing; 1 % below it stops the descent early.
  const EvalResult above =
      simulate_genes("cylinder", cap, {"environment.max_push_n=" + std::to_string(push * 1.01)});
  EXPECT_EQ(above.steps, free.steps);
  EXPECT_EQ(above.drive_force_n, free.drive_force_n);
  const EvalResult below =
      simulate_genes("cylinder", cap, {"environment.max_push_n=" + std::to_string(push * 0.99)});
  EXPECT_LT(below.steps, free.steps);
  EXPECT_LE(below.peak_push_n, push);
}

}  // namespace
}  // namespace gripfarm
