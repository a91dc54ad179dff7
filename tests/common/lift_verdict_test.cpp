// The lift verdict (common/lift_verdict.hpp, docs/model.md "What it means") at its boundary:
// exactly at the rule, and one representable double either side, for both overloads and both
// fitness kinds. The figures are chosen exactly representable (0.125 N, 1.5, 16), so "at the
// rule" is an exact equality and a `>=` written as `>` (or `<=` as `<`) fails here.

#include <gtest/gtest.h>

#include <cmath>

#include "common/eval_result.hpp"
#include "common/lift_verdict.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

constexpr double kWeightN = 0.125;
constexpr double kSafety = 1.5;
constexpr double kAtRuleN = kSafety * kWeightN;  // 0.1875, exact

Scenario holding_kind() {
  Scenario s;  // the gripper in the holding kind (the defaults)
  s.lift_safety = kSafety;
  return s;
}

EvalResult holding(double f_hold_n, bool penalised = false) {
  EvalResult r;
  r.penalised = penalised;
  r.f_weight_n = kWeightN;
  r.f_hold_n = f_hold_n;
  r.fitness = penalised ? 60 : kWeightN / f_hold_n;
  return r;
}

TEST(LiftVerdict, HoldingKindLiftsFromExactlyLiftSafetyTimesTheWeight) {
  const Scenario s = holding_kind();
  ASSERT_EQ(s.fitness_kind, FitnessKind::kHolding);
  EXPECT_TRUE(lifts(s, holding(kAtRuleN)));
  EXPECT_TRUE(lifts(s, holding(std::nextafter(kAtRuleN, 1.0))));
  EXPECT_FALSE(lifts(s, holding(std::nextafter(kAtRuleN, 0.0))));
  // A penalised result never lifts, whatever it held.
  EXPECT_FALSE(lifts(s, holding(10 * kAtRuleN, /*penalised=*/true)));
}

TEST(LiftVerdict, HoldingKindFromCachedFiguresUsesTheSafetyFactor) {
  const Scenario s = holding_kind();
  EXPECT_TRUE(lifts(s, false, kSafety, 99.0));
  EXPECT_TRUE(lifts(s, false, std::nextafter(kSafety, 2.0), 99.0));
  EXPECT_FALSE(lifts(s, false, std::nextafter(kSafety, 0.0), 0.0));
  EXPECT_FALSE(lifts(s, true, 10 * kSafety, 0.0));
}

TEST(LiftVerdict, ThesisKindAndAnalyticObjectivesLiftAtOrBelowTheThreshold) {
  Scenario thesis = holding_kind();
  thesis.fitness_kind = FitnessKind::kThesis;
  Scenario analytic;
  analytic.objective = "sphere";
  for (Scenario* s : {&thesis, &analytic}) {
    s->lift_threshold = 16;
    EvalResult r;
    r.penalised = false;  // a penalised result never lifts (APenalisedResultNeverLifts...)
    r.reason = Reason::kNone;
    r.f_hold_n = 0;  // the fitness decides, not the force
    r.fitness = 16;
    EXPECT_TRUE(lifts(*s, r)) << s->objective;
    r.fitness = std::nextafter(16.0, 0.0);
    EXPECT_TRUE(lifts(*s, r)) << s->objective;
    r.fitness = std::nextafter(16.0, 17.0);
    EXPECT_FALSE(lifts(*s, r)) << s->objective;
    EXPECT_TRUE(lifts(*s, false, 0.0, 16.0)) << s->objective;
    EXPECT_FALSE(lifts(*s, false, 100.0, std::nextafter(16.0, 17.0))) << s->objective;
  }
}

}  // namespace
}  // namespace gripfarm
