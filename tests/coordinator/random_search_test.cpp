// "random": the baseline.

#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "common/objectives.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/drive.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"

namespace gripfarm {
namespace {

using test::kCube;
using test::kNoLimit;
using test::sphere_of;

GaOptions baseline(int population, long long budget) {
  GaOptions o;
  o.algorithm = "random";
  o.population_size = population;
  o.max_evaluations = budget;
  o.fitness_limit = kNoLimit;
  return o;
}

TEST(RandomSearch, AsksInBatchesOfThePopulationSizeAndCutsTheLastOneToTheBudget) {
  auto random = make_optimizer(baseline(10, 25), kCube, 1);
  std::vector<std::size_t> sizes;
  while (!random->done()) {
    const auto batch = random->ask(1000);
    sizes.push_back(batch.size());
    for (const auto& ind : batch) random->tell(ind.id, sphere(ind.genes));
  }
  EXPECT_EQ(sizes, (std::vector<std::size_t>{10, 10, 5}));
  EXPECT_EQ(random->stop_reason(), "max_evaluations");
  ASSERT_EQ(random->history().size(), 3u);
  EXPECT_EQ(random->history().back().evaluations, 25);
}

TEST(RandomSearch, WithoutABudgetItEvaluatesPopulationSizeTimesGenerations) {
  GaOptions o = baseline(10, 0);
  o.generations = 4;
  auto random = make_optimizer(o, kCube, 1);
  EXPECT_EQ(drive(*random, sphere_of), 40);
}

// 2000 uniform points in [−5.12, 5.12]^8 all miss the ball sphere ≤ r² with probability
// (1 − p)^2000, p = V8(r) / 10.24^8 = (π^4/24) r^8 / 10.24^8. For r² = 23.5, p ≈ 0.0102 and the
// chance of a miss is below e^−20, while the mean of one point is 8 · 10.24²/12 ≈ 69.9.
TEST(RandomSearch, ClearlyImprovesOnTheSphereBeyondABoundDerivedFromTheBallVolume) {
  const double r2 = 23.5;
  const double p = std::pow(std::numbers::pi, 4) / 24 * std::pow(r2, 4) / std::pow(10.24, 8);
  ASSERT_GT(p, 0.01);
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    auto random = make_optimizer(baseline(50, 2000), kCube, seed);
    drive(*random, sphere_of);
    EXPECT_LT(random->best_fitness(), r2) << "seed " << seed;
    EXPECT_LT(random->best_fitness(), random->history().front().best_fitness + 1e-12);
  }
}

TEST(RandomSearch, SamplesUniformlyInsideTheInitialRange) {
  GaOptions o = baseline(100, 4000);
  o.init_lower = GeneVector(8, 1.0);
  o.init_upper = GeneVector(8, 3.0);
  auto random = make_optimizer(o, kCube, 2);
  double sum = 0;
  long long n = 0;
  while (!random->done()) {
    for (const auto& ind : random->ask(1000)) {
      for (double g : ind.genes) {
        ASSERT_GE(g, 1.0);
        ASSERT_LE(g, 3.0);
        sum += g;
        ++n;
      }
      random->tell(ind.id, 0.0);
    }
  }
  EXPECT_NEAR(sum / static_cast<double>(n), 2.0, 0.02);
}

TEST(RandomSearch, StopsAtTheFitnessLimitAfterTheBatchThatReachedIt) {
  GaOptions o = baseline(20, 100000);
  o.fitness_limit = 30.0;
  auto random = make_optimizer(o, kCube, 3);
  const long long evaluations = drive(*random, sphere_of);
  EXPECT_EQ(random->stop_reason(), "fitness_limit");
  EXPECT_LE(random->best_fitness(), 30.0);
  EXPECT_EQ(evaluations % 20, 0);
  EXPECT_LT(evaluations, 100000);
}

}  // namespace
}  // namespace gripfarm
