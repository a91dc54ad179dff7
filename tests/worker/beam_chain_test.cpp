// The beam chain against Euler-Bernoulli beam theory: a clamped cantilever with a tip load.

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

/// Tip deflection (m) of an n-element cantilever, clamped to the static world at x = 0, under a
/// downward tip force F, after it has come to rest.
double simulated_tip_deflection(int n, double force_n) {
  OdeWorld world;
  dWorldSetGravity(world.id(), 0, 0, 0);
  const double l = kLength / n;
  const double ei = bending_stiffness(kE, kWidth, kThickness);
  std::vector<ChainElement> elements;
  std::vector<double> stiffness;
  for (int i = 0; i < n; ++i) {
    elements.push_back({Vec2(i * l, 0), Vec2((i + 1) * l, 0), kWidth});
    // The clamped end stands for half an element; inner joints for half of each neighbour.
    stiffness.push_back(i == 0 ? joint_stiffness(0, std::numeric_limits<double>::infinity(), l, ei)
                               : joint_stiffness(l, ei, l, ei));
  }
  const double damping = 1e-4;
  BeamChain chain(world.id(), nullptr, elements, stiffness, damping, kThickness, 980);
  const double h = 1e-3;
  chain.set_time_step(h);
  for (int step = 0; step < 3000; ++step) {
    const Vec2 tip = chain.end(n - 1);
    dBodyAddForceAtPos(chain.body(n - 1), 0, -force_n, 0, tip.x(), tip.y(), 0);
    chain.update_spring_angles();
    dWorldStep(world.id(), h);
    chain.project_to_plane();
  }
  return -chain.end(n - 1).y();
}

double theory_tip_deflection(double force_n) {
  return force_n * std::pow(kLength, 3) / (3 * bending_stiffness(kE, kWidth, kThickness));
}

TEST(BeamChain, JointStiffnessIsTheSeriesComplianceOfTwoHalfElements) {
  EXPECT_DOUBLE_EQ(joint_stiffness(0.01, 2.0, 0.01, 2.0), 2.0 / 0.01);
  EXPECT_DOUBLE_EQ(joint_stiffness(0, std::numeric_limits<double>::infinity(), 0.01, 2.0),
                   2 * 2.0 / 0.01);
  EXPECT_DOUBLE_EQ(joint_stiffness(0.02, 1.0, 0.01, 2.0), 1.0 / (0.01 / 1.0 + 0.005 / 2.0));
}

TEST(BeamChain, FiveElementCantileverDeflectsWithinThreePercentOfTheory) {
  const double force = 1e-3;  // N: a small load, about 1% of the beam length
  const double theory = theory_tip_deflection(force);
  ASSERT_LT(theory, 0.02 * kLength);
  const double simulated = simulated_tip_deflection(5, force);
  EXPECT_NEAR(simulated / theory, 1.0, 0.03)
      << "simulated " << simulated << " m, theory " << theory << " m";
}

TEST(BeamChain, CantileverErrorShrinksAsElementCountGrows) {
  const double force = 1e-3;
  const double theory = theory_tip_deflection(force);
  double previous_error = std::numeric_limits<double>::infinity();
  for (int n : {3, 5, 10, 20}) {
    const double error = std::abs(simulated_tip_deflection(n, force) / theory - 1);
    EXPECT_LT(error, previous_error) << "n = " << n;
    // The lumped model predicts exactly 1 + 1/(2 n^2) for this joint placement.
    EXPECT_NEAR(error, 1.0 / (2.0 * n * n), 0.003) << "n = " << n;
    previous_error = error;
  }
}

TEST(BeamChain, SpringDamperErpCfmReproduceTheOdeManualFormula) {
  const SoftConstraint sc = spring_damper(100.0, 2.0, 0.01);
  EXPECT_DOUBLE_EQ(sc.erp, 0.01 * 100 / (0.01 * 100 + 2));
  EXPECT_DOUBLE_EQ(sc.cfm, 1 / (0.01 * 100 + 2));
}

}  // namespace
}  // namespace gripfarm
