// The descent as a unit (worker/phases/descent.hpp): its plan covers the distance left after the
// free fall in whole steps at most at the thesis speed, and a push limit stops it with the
// distance still to go, or (thesis model) where it is.

#include <gtest/gtest.h>

#include <cmath>

#include "tests/worker/bundled_designs.hpp"
#include "tests/worker/phase_scene.hpp"
#include "worker/phases/descent.hpp"
#include "worker/phases/trace_recorder.hpp"

namespace gripfarm {
namespace {

TEST(DescentPlan, CoversTheDistanceLeftInTheFewestWholeStepsAtMostAtTheThesisSpeed) {
  for (const char* name : {"box", "cylinder", "polygon"}) {
    for (const Scenario& s : {test::solid_bundled(name), test::bundled(name)}) {
      const test::PhaseScene p(s, *s.example_genes);
      const double h = s.simulation.time_step_s;
      const double speed_m_s = s.environment.speed_mm_s * kMetresPerMm;
      const double travel_m = (s.environment.descent_mm - p.plan.skipped_mm) * kMetresPerMm;
      ASSERT_GE(p.plan.skipped_mm, 0) << name;
      ASSERT_LE(p.plan.skipped_mm, s.environment.descent_mm) << name;
      EXPECT_NEAR(-p.plan.vy_m_s * p.plan.steps * h, travel_m, 1e-12) << name;
      EXPECT_LE(-p.plan.vy_m_s, speed_m_s * (1 + 1e-12)) << name;
      if (p.plan.steps > 1) {
        EXPECT_LT((p.plan.steps - 1) * h * speed_m_s, travel_m) << name;
      }
      // The skipped fall took the time it takes at the thesis speed.
      EXPECT_DOUBLE_EQ(p.plan.start_time_s, p.plan.skipped_mm / s.environment.speed_mm_s);
    }
  }
}

TEST(Descent, ACompleteDescentTakesEveryPlannedStep) {
  const Scenario s = test::solid_bundled("box");
  test::PhaseScene p(s, *s.example_genes);
  const TraceSink none;
  TraceRecorder trace(none, 10, 0, 0);
  const DescentResult r = run_descent(*p.scene, s, p.plan, p.clock, trace);
  ASSERT_EQ(r.end, PhaseEnd::kCompleted);
  EXPECT_FALSE(r.stopped_at_push_limit);
  EXPECT_EQ(p.clock.steps(), p.plan.steps);
  EXPECT_NEAR(p.clock.time_s(), p.plan.start_time_s + p.plan.steps * s.simulation.time_step_s,
              1e-9);
  EXPECT_LE(r.peak_push_n, s.environment.max_push_n);
}

TEST(Descent, ThePushLimitStopsItWithTheDistanceOfTheStepsNotTaken) {
  const Scenario s = test::solid_bundled("cylinder", {"environment.max_push_n=0.3"});
  test::PhaseScene p(s, *s.example_genes);
  const TraceSink none;
  TraceRecorder trace(none, 10, 0, 0);
  const DescentResult r = run_descent(*p.scene, s, p.plan, p.clock, trace);
  ASSERT_EQ(r.end, PhaseEnd::kPushLimit);
  EXPECT_GT(r.peak_push_n, 0.3);
  ASSERT_LT(p.clock.steps(), p.plan.steps);
  const double step_mm = -p.plan.vy_m_s * s.simulation.time_step_s / kMetresPerMm;
  EXPECT_NEAR(r.remaining_mm, (p.plan.steps - p.clock.steps()) * step_mm, 1e-9);
}

TEST(Descent, InTheThesisModelThePushLimitStopsTheRobotWhereItIs) {
  const Scenario s = test::bundled("cylinder", {"environment.max_push_n=0.3"});
  test::PhaseScene p(s, test::thesis_example_genes("cylinder"));
  const TraceSink none;
  TraceRecorder trace(none, 10, 0, 0);
  const DescentResult r = run_descent(*p.scene, s, p.plan, p.clock, trace);
  EXPECT_EQ(r.end, PhaseEnd::kCompleted);
  ASSERT_TRUE(r.stopped_at_push_limit);
  EXPECT_GT(r.peak_push_n, 0.3);
  EXPECT_LT(p.clock.steps(), p.plan.steps);
}

}  // namespace
}  // namespace gripfarm
