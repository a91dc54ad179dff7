// The scoring of a simulated design (worker/fitness.hpp) against its rules in docs/model.md:
// the penalties of a run a phase ended and their grades, the thesis' F_weight / F_support, the
// object_pushed check, the fitness kinds and the no-grip grade y / (y + H).

#include <gtest/gtest.h>

#include "common/object_shape.hpp"
#include "tests/worker/bundled_designs.hpp"
#include "worker/fitness.hpp"

namespace gripfarm {
namespace {

HeldState tips_at(double left_y_mm, double right_y_mm) {
  HeldState held;
  held.left.tip_end_mm = Vec2(-5, left_y_mm);
  held.right.tip_end_mm = Vec2(5, right_y_mm);
  return held;
}

TEST(Fitness, TheWeightIsTheObjectsMassTimesGravity) {
  const Scenario s = test::solid_bundled("box");
  EXPECT_DOUBLE_EQ(object_weight_n(s), s.object.mass_g * 1e-3 * s.environment.gravity_m_s2);
}

TEST(Fitness, APushLimitIsGradedByTheShareOfTheDescentStillToGo) {
  const Scenario s = test::solid_bundled("box");
  // The whole descent still to go: v / (v + scale) with v = scale.
  const EvalResult r = stopped_result(s, PhaseEnd::kPushLimit, s.environment.descent_mm, {});
  EXPECT_EQ(r.reason, Reason::kPushLimit);
  EXPECT_DOUBLE_EQ(r.grade, 0.5);
  EXPECT_DOUBLE_EQ(r.fitness, s.penalties.push_limit + 0.5);
  EXPECT_EQ(stopped_result(s, PhaseEnd::kPushLimit, 0, {}).grade, 0.0);  // the hold's
}

TEST(Fitness, AnOverstrainedRunIsGradedByItsLargestStrainBeyondTheLimit) {
  const Scenario s = test::solid_bundled("box");
  StrainReport strain;
  strain.max_strain = 2 * s.material.max_strain;
  const EvalResult r = stopped_result(s, PhaseEnd::kOverstrained, 0, strain);
  EXPECT_EQ(r.reason, Reason::kOverstrained);
  EXPECT_DOUBLE_EQ(r.grade, 0.5);
  EXPECT_DOUBLE_EQ(r.fitness, s.penalties.overstrained + 0.5);
}

TEST(Fitness, AnUnstableRunScoresThePenaltyUngraded) {
  const Scenario s = test::solid_bundled("box");
  const EvalResult r = stopped_result(s, PhaseEnd::kUnstable, 10, {});
  EXPECT_EQ(r.reason, Reason::kUnstable);
  EXPECT_EQ(r.fitness, s.penalties.unstable);
  EXPECT_EQ(r.grade, 0.0);
  EXPECT_FALSE(r.lift);
}

TEST(Fitness, TheThesisFigureIsTheWeightOverTheSupport) {
  EvalResult r;
  r.f_weight_n = 0.06;
  r.f_support_n = 0.03;
  EXPECT_DOUBLE_EQ(thesis_fitness(r), 2.0);
}

TEST(Fitness, AnObjectPushedTwiceTheAllowedShiftFailsGradedByTheExcess) {
  const Scenario s = test::solid_bundled("box");
  const ObjectShape object_mm = ObjectShape::from_spec(s.object, 1.0);
  EvalResult r = held_result(s, tips_at(5, 5), 0);
  r.object_shift_mm = 2 * s.penalties.object_shift_mm;
  ASSERT_TRUE(fails_post_checks(r, s, object_mm, tips_at(5, 5)));
  EXPECT_EQ(r.reason, Reason::kObjectPushed);
  EXPECT_DOUBLE_EQ(r.grade, 0.5);  // an excess of 1 (allowed shifts) on a scale of 1
  EXPECT_DOUBLE_EQ(r.fitness, s.penalties.object_pushed + 0.5);
  EXPECT_EQ(r.thesis_fitness, r.fitness);
}

TEST(Fitness, TheNoGripGradeIsTheLowestTipsHeightOverItPlusTheObjectsHeight) {
  const ObjectShape box = ObjectShape::from_spec(test::solid_bundled("box").object, 1.0);
  const double top = box.top_y();
  EXPECT_DOUBLE_EQ(no_grip_grade(tips_at(top, 2 * top), box), 0.5);  // the lower tip counts
  EXPECT_DOUBLE_EQ(no_grip_grade(tips_at(3 * top, top / 3), box), 0.25);
  EXPECT_EQ(no_grip_grade(tips_at(-1, 4), box), 0.0);  // below the table counts as on it
  EXPECT_LT(no_grip_grade(tips_at(top, top), box), no_grip_grade(tips_at(top + 1, top + 1), box));
}

TEST(Fitness, HoldingKindScoresTheWeightOverTheHoldAndNoGripBelowAShareOfTheWeight) {
  const Scenario s = test::solid_bundled("box");
  const ObjectShape box = ObjectShape::from_spec(s.object, 1.0);
  const HeldState held = tips_at(box.top_y(), box.top_y());
  EvalResult r = held_result(s, held, 0);
  score_pulled(r, s, 2 * r.f_weight_n, box, held);
  EXPECT_FALSE(r.penalised);
  EXPECT_DOUBLE_EQ(r.fitness, 0.5);
  EXPECT_DOUBLE_EQ(r.safety_factor, 2.0);
  EXPECT_TRUE(r.holds_2d);

  EvalResult weak = held_result(s, held, 0);
  score_pulled(weak, s, weak.f_weight_n / (2 * s.penalties.no_grip), box, held);
  EXPECT_EQ(weak.reason, Reason::kNoGrip);
  EXPECT_DOUBLE_EQ(weak.pullout.grade, 0.5);  // the tips at the object's height
  EXPECT_DOUBLE_EQ(weak.fitness, s.penalties.no_grip + 0.5);
  EXPECT_FALSE(weak.holds_2d);
}

TEST(Fitness, ThesisKindScoresTheThesisFigureWhateverTheHold) {
  const Scenario s = test::solid_bundled("box", {"fitness.kind=thesis"});
  const ObjectShape box = ObjectShape::from_spec(s.object, 1.0);
  EvalResult r = held_result(s, tips_at(1, 1), 0);
  r.thesis_fitness = 3.5;
  score_pulled(r, s, 0, box, tips_at(1, 1));
  EXPECT_FALSE(r.penalised);
  EXPECT_EQ(r.fitness, 3.5);
  EXPECT_EQ(r.f_hold_n, 0.0);
}

}  // namespace
}  // namespace gripfarm
