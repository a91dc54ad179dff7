#include "coordinator/optimizers/mutation.hpp"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

namespace gripfarm {
namespace {

const Bounds kBounds{GeneVector(4, 0.0), GeneVector(4, 10.0)};

void expect_inside(const GeneVector& genes, const Bounds& bounds) {
  for (std::size_t i = 0; i < genes.size(); ++i) {
    EXPECT_GE(genes[i], bounds.lower[i]);
    EXPECT_LE(genes[i], bounds.upper[i]);
  }
}

TEST(Mutation, GaussianMutantsStayInsideTheBoundsEvenWithHugeSigma) {
  Engine engine(1);
  for (int k = 0; k < 500; ++k) {
    expect_inside(gaussian_mutation({0.0, 10.0, 5.0, 9.9}, 50.0, kBounds, engine), kBounds);
  }
}

TEST(Mutation, GaussianSigmaIsAFractionOfTheWidth) {
  Engine engine(2);
  const GeneVector parent{5.0, 5.0, 5.0, 5.0};
  double sum_sq = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double d = gaussian_mutation(parent, 0.01, kBounds, engine)[0] - 5.0;
    sum_sq += d * d;
  }
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.1, 0.005);  // 0.01 · width 10
}

TEST(Mutation, GaussianSigmaShrinksLinearlyOverTheGenerationsAsInMatlab) {
  EXPECT_DOUBLE_EQ(gaussian_sigma(1.0, 1.0, 0, 100), 1.0);
  EXPECT_DOUBLE_EQ(gaussian_sigma(1.0, 1.0, 50, 100), 0.5);
  EXPECT_DOUBLE_EQ(gaussian_sigma(2.0, 0.5, 100, 100), 1.0);
  EXPECT_DOUBLE_EQ(gaussian_sigma(1.0, 1.0, 100, 100), 0.0);
  EXPECT_DOUBLE_EQ(gaussian_sigma(1.0, 1.0, 150, 100), 0.0);
}

TEST(Mutation, AdaptiveStepGrowsAfterSuccessShrinksAfterFailureWithinItsLimits) {
  AdaptiveStep step(0.25, 2.0, 1e-3);
  step.update(3, 10);  // 30 % > 1/5
  EXPECT_DOUBLE_EQ(step.length(), 0.5);
  step.update(1, 10);
  EXPECT_DOUBLE_EQ(step.length(), 0.25);
  step.update(2, 10);  // exactly 1/5: unchanged
  EXPECT_DOUBLE_EQ(step.length(), 0.25);
  step.update(0, 0);  // no trials: unchanged
  EXPECT_DOUBLE_EQ(step.length(), 0.25);
  for (int k = 0; k < 10; ++k) step.update(10, 10);
  EXPECT_DOUBLE_EQ(step.length(), 1.0);
  for (int k = 0; k < 30; ++k) step.update(0, 10);
  EXPECT_DOUBLE_EQ(step.length(), 1e-3);
}

TEST(Mutation, AdaptiveFeasibleMutantsStayInsideTheBoundsAndMoveOffABound) {
  Engine engine(3);
  const GeneVector corner{0.0, 10.0, 0.0, 10.0};
  int moved = 0;
  for (int k = 0; k < 1000; ++k) {
    const GeneVector child = adaptive_feasible_mutation(corner, 1.0, kBounds, engine);
    expect_inside(child, kBounds);
    moved += child != corner;
  }
  EXPECT_EQ(moved, 1000) << "directions pointing out of the box are turned inwards";
}

TEST(Mutation, AdaptiveFeasibleLengthsSpanFromTheAdaptiveStepUpToTheWidth) {
  Engine engine(4);
  const GeneVector centre{5.0, 5.0, 5.0, 5.0};
  int short_steps = 0, long_steps = 0;
  // Log-uniform between 1e-6 and 1 of the width: short steps are common, long jumps still happen.
  for (int k = 0; k < 4000; ++k) {
    const GeneVector child = adaptive_feasible_mutation(centre, 1e-6, kBounds, engine);
    double largest = 0;
    for (std::size_t i = 0; i < child.size(); ++i) largest = std::max(largest, std::abs(child[i] - 5.0));
    short_steps += largest < 1e-3;
    long_steps += largest > 1.0;
  }
  EXPECT_GT(short_steps, 1000);
  EXPECT_GT(long_steps, 100);
  // A step length of 1 leaves only full-width jumps, cut at the bounds.
  int tiny = 0;
  for (int k = 0; k < 1000; ++k) {
    const GeneVector child = adaptive_feasible_mutation(centre, 1.0, kBounds, engine);
    for (std::size_t i = 0; i < child.size(); ++i) tiny += child[i] != 5.0 && std::abs(child[i] - 5.0) < 1e-3;
  }
  EXPECT_LT(tiny, 5);
}

TEST(Mutation, KindNamesAreParsedAndUnknownNamesRejected) {
  EXPECT_EQ(mutation_kind("adaptive_feasible"), MutationKind::kAdaptiveFeasible);
  EXPECT_EQ(mutation_kind("gaussian"), MutationKind::kGaussian);
  EXPECT_THROW(mutation_kind("uniform"), std::invalid_argument);
}

}  // namespace
}  // namespace gripfarm
