// Coulomb's law on the load the pull-out counts (half_model.cpp, force_on_object): in every pull
// step the friction part of the gripper's force on the object is at most mu times that step's
// own normal force, and a contact sliding along the box's vertical side is at that bound. The
// friction row's bound in ODE lags one step (mu times the previous step's normal force), so in a
// step whose normal force fell, ODE's friction exceeds mu·F_n and only the count's cap keeps the
// load to Coulomb's law; the test makes sure such steps happen.

#include <gtest/gtest.h>

#include <cmath>

#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "tests/worker/bundled_designs.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/phases/lift.hpp"
#include "worker/phases/pull.hpp"
#include "worker/phases/trace_recorder.hpp"
#include "worker/trace.hpp"

namespace gripfarm {
namespace {

/// The thesis model's pinch on the box: its tips touch only the vertical sides, whose tangent
/// is vertical, so all of the upward load is friction (Pullout.APinchOnTheBoxSides...).
constexpr const char* kPinch = "4.2890,4.3685,10.7103,3.7199,5.6575,4.8824,7.7592,9.7884";

/// The scene after the descent and the hold, as simulate_gripper leaves it for the pull-out
/// (the thesis model descends without friction; the free fall is not skipped here).
struct HeldScene {
  explicit HeldScene(const Scenario& s, const Genes& g)
      : object_m(ObjectShape::from_spec(s.object, kMetresPerMm)),
        scene(s, right_half_layout(g, s.elements, s.environment.pos_ground_mm),
              s.simulation.use_symmetry && object_m.mirror_symmetric(), object_m, descent_vy(s),
              s.material.density_kg_m3 * g.l1_mm * g.w1_mm * s.material.thickness_mm * 1e-9 *
                  s.environment.gravity_m_s2,
              s.object.mass_g * 1e-3) {
    const double h = s.simulation.time_step_s;
    scene.set_time_step(h);
    for (long long k = 0; k < descent_steps(s); ++k) scene.step(descent_vy(s), 0.0, true);
    SimClock clock;
    settled = scene.settle(s.simulation, h, 0.0, clock, [] {});
  }
  static long long descent_steps(const Scenario& s) {
    return static_cast<long long>(
        std::ceil(s.environment.descent_mm / s.environment.speed_mm_s / s.simulation.time_step_s));
  }
  static double descent_vy(const Scenario& s) {
    return -s.environment.descent_mm * kMetresPerMm / (descent_steps(s) * s.simulation.time_step_s);
  }
  ObjectShape object_m;
  GripperScene scene;
  bool settled{false};
};

TEST(FrictionCap, ThePulledLoadIsMuTimesThisStepsNormalForceAtMost) {
  const Scenario s = test::bundled("box");
  const double mu = s.object.mu;
  HeldScene held(s, Genes::parse_csv(kPinch));
  ASSERT_TRUE(held.settled);
  GripperScene& scene = held.scene;

  int pull_steps = 0, saturated = 0, saturated_with_falling_normal = 0;
  double worst_excess = 0, previous_normal = 0;
  // A frame of every step (trace_every 1) reads the scene after each step.
  const TraceSink each_step = [&](const TraceFrame& frame) {
    if (frame.phase != "pull") return;
    ++pull_steps;
    const double normal = scene.normal_force_on_object();
    // The upward load less what the normal forces hold up: friction's vertical part.
    const double friction = scene.load_on_object().y() - scene.normal_lift_on_object();
    if (normal > 0) {
      const double ratio = std::abs(friction) / (mu * normal);
      worst_excess = std::max(worst_excess, ratio - 1);
      if (ratio > 0.999) {
        ++saturated;
        if (normal < previous_normal * (1 - 1e-6)) ++saturated_with_falling_normal;
      }
    }
    previous_normal = normal;
  };
  SimClock clock;
  TraceRecorder trace(each_step, 1, 0.0, 0.0);
  const LiftResult lift = run_lift(scene, s, clock, trace);
  ASSERT_NE(lift.end, PhaseEnd::kUnstable);
  const PullResult out =
      lift.end == PhaseEnd::kCompleted ? run_pull(scene, s, clock, trace) : PullResult{};
  ASSERT_NE(out.end, PhaseEnd::kUnstable);
  ASSERT_GT(pull_steps, 10);
  EXPECT_LE(worst_excess, 1e-9) << "friction counted beyond mu·F_n";
  // The other side of the bound: sliding along the side, friction is at it, not below.
  EXPECT_GT(saturated, pull_steps / 4) << "of " << pull_steps << " pull steps";
  EXPECT_GT(saturated_with_falling_normal, 0)
      << "no sliding step with a falling normal force: the cap would not be exercised";
  EXPECT_GT(out.f_hold_n, 0);
}

}  // namespace
}  // namespace gripfarm
