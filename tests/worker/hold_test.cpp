// The hold as a unit (worker/phases/hold.hpp): it ends at rest (or after settle_s), steps at
// time_step_s × settle_step_factor, and under mirror symmetry reads the left half as the right
// half's mirror image.

#include <gtest/gtest.h>

#include <cmath>

#include "tests/worker/bundled_designs.hpp"
#include "tests/worker/phase_scene.hpp"
#include "worker/phases/descent.hpp"
#include "worker/phases/hold.hpp"
#include "worker/phases/trace_recorder.hpp"

namespace gripfarm {
namespace {

TEST(Hold, EndsAtRestWithinSettleSAtTheLargerStep) {
  const Scenario s = test::solid_bundled("box");
  test::PhaseScene p(s, *s.example_genes);
  const TraceSink none;
  TraceRecorder trace(none, 10, 0, 0);
  ASSERT_EQ(run_descent(*p.scene, s, p.plan, p.clock, trace).end, PhaseEnd::kCompleted);
  const long long descent_steps = p.clock.steps();
  const double descent_end_s = p.clock.time_s();
  const HoldResult r = run_hold(*p.scene, s, p.clock, trace);
  ASSERT_EQ(r.end, PhaseEnd::kCompleted);
  const double h_settle = s.simulation.time_step_s * s.simulation.settle_step_factor;
  const long long hold_steps = p.clock.steps() - descent_steps;
  EXPECT_GT(hold_steps, 0);
  EXPECT_LE(hold_steps, static_cast<long long>(std::ceil(s.simulation.settle_s / h_settle)));
  EXPECT_NEAR(p.clock.time_s() - descent_end_s, hold_steps * h_settle, 1e-9);
  if (hold_steps < std::ceil(s.simulation.settle_s / h_settle)) {
    EXPECT_LT(p.scene->max_speed(), s.simulation.rest_speed_mm_s * kMetresPerMm);
  }
}

TEST(Hold, UnderSymmetryTheLeftHalfIsTheRightHalfsMirrorImage) {
  const Scenario s = test::solid_bundled("cylinder");
  test::PhaseScene p(s, *s.example_genes);
  ASSERT_TRUE(p.symmetric);
  const TraceSink none;
  TraceRecorder trace(none, 10, 0, 0);
  ASSERT_EQ(run_descent(*p.scene, s, p.plan, p.clock, trace).end, PhaseEnd::kCompleted);
  const HoldResult r = run_hold(*p.scene, s, p.clock, trace);
  ASSERT_EQ(r.end, PhaseEnd::kCompleted);
  const HeldState& held = r.held;
  EXPECT_EQ(held.left.tip_end_mm.x(), -held.right.tip_end_mm.x());
  EXPECT_EQ(held.left.tip_end_mm.y(), held.right.tip_end_mm.y());
  EXPECT_EQ(held.left.contacts.size(), held.right.contacts.size());
  for (const ContactReport& c : held.left.contacts) EXPECT_EQ(c.side, "left");
}

}  // namespace
}  // namespace gripfarm
