// The trace recorder (worker/phases/trace_recorder.hpp): a frame every `every` steps of the
// clock's stage, never two at one simulated time, and in the pull-out each phase's first step.

#include <gtest/gtest.h>

#include <vector>

#include "tests/worker/bundled_designs.hpp"
#include "tests/worker/phase_scene.hpp"
#include "worker/phases/trace_recorder.hpp"

namespace gripfarm {
namespace {

struct Recorded {
  std::vector<TraceFrame> frames;
  TraceSink sink = [this](const TraceFrame& f) { frames.push_back(f); };
};

TEST(TraceRecorder, RecordsEveryNthStepAndNeverTwiceAtOneTime) {
  const Scenario s = test::solid_bundled("box");
  test::PhaseScene p(s, *s.example_genes);
  Recorded out;
  TraceRecorder trace(out.sink, 3, s.example_genes->l1_mm, s.example_genes->w1_mm);
  for (int k = 1; k <= 10; ++k) {
    p.clock.tick(0.01);
    trace.after_step(*p.scene, p.clock, "descent");
    if (k == 9) trace.record(*p.scene, p.clock, "descent");  // at step 9's time: already there
  }
  ASSERT_EQ(out.frames.size(), 3u);  // steps 3, 6 and 9
  EXPECT_EQ(out.frames[2].phase, "descent");
  trace.record(*p.scene, p.clock, "hold");  // step 10: a new time
  trace.record(*p.scene, p.clock, "hold");
  ASSERT_EQ(out.frames.size(), 4u);
  EXPECT_EQ(out.frames[3].phase, "hold");
  EXPECT_EQ(out.frames[3].time_s, p.clock.time_s());
  EXPECT_LT(out.frames[2].time_s, out.frames[3].time_s);
}

TEST(TraceRecorder, InThePullOutEachPhasesFirstStepIsRecordedAndItsStageCountsTheSteps) {
  const Scenario s = test::solid_bundled("box");
  test::PhaseScene p(s, *s.example_genes);
  Recorded out;
  TraceRecorder trace(out.sink, 5, 1, 1);
  for (int k = 0; k < 4; ++k) p.clock.tick(0.01);  // the steps before the pull-out
  p.clock.start_stage();
  std::vector<double> step_times;
  for (int k = 1; k <= 6; ++k) {
    p.clock.tick(0.01);
    step_times.push_back(p.clock.time_s());
    trace.after_pullout_step(*p.scene, p.clock, k <= 2 ? "lift" : "pull");
  }
  // The stage's steps 1 (the lift's first), 3 (the pull's first) and 5 (the 5th of the stage;
  // the 5th of the run would be step 1, the 10th step 6).
  ASSERT_EQ(out.frames.size(), 3u);
  EXPECT_EQ(out.frames[0].phase, "lift");
  EXPECT_EQ(out.frames[0].time_s, step_times[0]);
  EXPECT_EQ(out.frames[1].phase, "pull");
  EXPECT_EQ(out.frames[1].time_s, step_times[2]);
  EXPECT_EQ(out.frames[2].time_s, step_times[4]);
}

TEST(TraceRecorder, WithoutASinkCallsNothing) {
  const Scenario s = test::solid_bundled("box");
  test::PhaseScene p(s, *s.example_genes);
  const TraceSink none;
  TraceRecorder trace(none, 1, 1, 1);
  p.clock.tick(0.01);
  // Calling the empty function would throw std::bad_function_call.
  EXPECT_NO_THROW(trace.after_step(*p.scene, p.clock, "descent"));
  EXPECT_NO_THROW(trace.record(*p.scene, p.clock, "descent"));
}

}  // namespace
}  // namespace gripfarm
