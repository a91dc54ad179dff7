// The planar pin (two distance rows, JointPin::kPlanar) against the ball joint it replaces in the
// full model: the same chain under the same loads comes to the same rest state, carries the
// same force at its root and stays joined.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "worker/beam_chain.hpp"
#include "worker/ode_world.hpp"

namespace gripfarm {
namespace {

constexpr double kE = 8.9e6;         // HMA Young's modulus, Pa
constexpr double kWidth = 3e-3;      // m
constexpr double kThickness = 7e-3;  // m
constexpr double kLength = 50e-3;    // m, whole beam
constexpr int kElements = 5;

struct RestState {
  Vec2 tip;
  Vec2 root_force;
  double largest_gap_m{0};  ///< largest distance between an element's start and its parent's end
};

/// A 5-element cantilever clamped to the static world at x = 0, stepped to rest under a tip
/// force `load` (N).
RestState cantilever_at_rest(JointPin pin, const Vec2& load) {
  OdeWorld world;
  dWorldSetGravity(world.id(), 0, 0, 0);
  const double l = kLength / kElements;
  const double ei = bending_stiffness(kE, kWidth, kThickness);
  std::vector<ChainElement> elements;
  std::vector<double> stiffness;
  for (int i = 0; i < kElements; ++i) {
    elements.push_back({Vec2(i * l, 0), Vec2((i + 1) * l, 0), kWidth});
    stiffness.push_back(i == 0 ? joint_stiffness(0, std::numeric_limits<double>::infinity(), l, ei)
                               : joint_stiffness(l, ei, l, ei));
  }
  BeamChain chain(world.id(), nullptr, elements, stiffness, 1e-4, kThickness, 980, pin);
  const double h = 1e-3;
  chain.set_time_step(h);
  for (int step = 0; step < 3000; ++step) {
    const Vec2 tip = chain.end(kElements - 1);
    dBodyAddForceAtPos(chain.body(kElements - 1), load.x(), load.y(), 0, tip.x(), tip.y(), 0);
    chain.update_spring_angles();
    dWorldStep(world.id(), h);
    chain.project_to_plane();
  }
  RestState out{chain.end(kElements - 1), chain.root_force(), chain.start(0).norm()};
  for (int i = 1; i < kElements; ++i)
    out.largest_gap_m = std::max(out.largest_gap_m, (chain.start(i) - chain.end(i - 1)).norm());
  return out;
}

// The small load moves the tip 0.3 mm, the large ones 7 and 14 mm (the tip turned by about
// 25°), where a pin that held only to first order would drift from the ball joint.
TEST(PlanarPin, CantileverComesToTheBallJointsRestStateUnderSmallAndLargeLoads) {
  for (const Vec2& load : {Vec2(0, -1e-3), Vec2(0, -5e-2), Vec2(3e-2, 3e-2)}) {
    const RestState ball = cantilever_at_rest(JointPin::kBall, load);
    const RestState planar = cantilever_at_rest(JointPin::kPlanar, load);
    const Vec2 straight(kLength, 0);
    const double deflection = (ball.tip - straight).norm();
    ASSERT_GT(deflection, 1e-4) << "the load must bend the beam";
    EXPECT_LT((planar.tip - ball.tip).norm(), 1e-9 * deflection)
        << "load " << load.transpose() << ": planar tip " << planar.tip.transpose()
        << ", ball tip " << ball.tip.transpose();
  }
}

// At rest the clamp holds the whole tip load, along both axes: the pin's two rows together.
TEST(PlanarPin, RootCarriesTheWholeTipLoadAlongBothAxes) {
  const Vec2 load(2e-2, -3e-2);
  const RestState planar = cantilever_at_rest(JointPin::kPlanar, load);
  EXPECT_NEAR(planar.root_force.x(), -load.x(), 1e-6 * load.norm());
  EXPECT_NEAR(planar.root_force.y(), -load.y(), 1e-6 * load.norm());
}

// The joints stay joined: the gap is the constraint's drift, far below a micrometre.
TEST(PlanarPin, ElementsStayJoinedUnderALargeLoad) {
  const RestState planar = cantilever_at_rest(JointPin::kPlanar, Vec2(0, -5e-2));
  EXPECT_LT(planar.largest_gap_m, 1e-9);
}

}  // namespace
}  // namespace gripfarm
