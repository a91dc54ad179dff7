// "ivakpour": the thesis' real-coded GA.

#include "coordinator/optimizers/ivakpour_ga.hpp"

#include <limits>

#include <gtest/gtest.h>

#include "common/objectives.hpp"
#include "coordinator/optimizers/drive.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"

namespace gripfarm {
namespace {

using test::kCube;
using test::kNoLimit;
using test::sphere_of;

GaOptions thesis_run() {
  GaOptions o;
  o.algorithm = "ivakpour";
  o.population_size = 14;
  o.generations = 200;
  o.fitness_limit = kNoLimit;
  return o;
}

TEST(Ivakpour, FindsTheOptimumOfThe8DSphereWithin1e2InAtMost2800Evaluations) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    auto ga = make_optimizer(thesis_run(), kCube, seed);
    EXPECT_LE(drive(*ga, sphere_of), 14 + 199 * 12);
    EXPECT_LT(ga->best_fitness(), 1e-2) << "seed " << seed;
  }
}

TEST(Ivakpour, KeepsTwoElitesAndBreedsTheRestWithFewerNewcomersEveryTenGenerations) {
  const auto r1 = IvakpourGa::roles(1, 14);
  EXPECT_EQ(r1.elites, 2);
  EXPECT_EQ(r1.gaussian_mutants, 2);
  EXPECT_EQ(r1.random_newcomers, 2);
  EXPECT_EQ(r1.crossover_children, 8);
  EXPECT_EQ(IvakpourGa::roles(9, 14).random_newcomers, 2);
  EXPECT_EQ(IvakpourGa::roles(10, 14).random_newcomers, 1);
  EXPECT_EQ(IvakpourGa::roles(10, 14).crossover_children, 9);
  EXPECT_EQ(IvakpourGa::roles(20, 14).random_newcomers, 0);
  EXPECT_EQ(IvakpourGa::roles(20, 14).crossover_children, 10);
  const auto tiny = IvakpourGa::roles(1, 3);
  EXPECT_EQ(tiny.elites, 2);
  EXPECT_EQ(tiny.gaussian_mutants + tiny.random_newcomers + tiny.crossover_children, 1);
  EXPECT_EQ(IvakpourGa::roles(0, 14).random_newcomers, 14);
}

TEST(Ivakpour, AsksOnlyForTheNonElitesAfterTheFirstGeneration) {
  auto ga = make_optimizer(thesis_run(), kCube, 2);
  auto first = ga->ask(100);
  ASSERT_EQ(first.size(), 14u);
  for (const auto& ind : first) ga->tell(ind.id, sphere(ind.genes));
  EXPECT_EQ(ga->ask(100).size(), 12u);
}

TEST(Ivakpour, NeverStopsForAStallBeforeTwentyGenerations) {
  auto ga = make_optimizer(thesis_run(), kCube, 3);
  drive(*ga, [](std::span<const double>) { return 7.0; });
  EXPECT_EQ(ga->stop_reason(), "stall");
  EXPECT_EQ(ga->history().size(), 20u);
}

TEST(Ivakpour, StopsAtTheConfiguredGenerationsWhenThatComesFirst) {
  GaOptions o = thesis_run();
  o.generations = 12;
  auto ga = make_optimizer(o, kCube, 3);
  EXPECT_EQ(drive(*ga, sphere_of), 14 + 11 * 12);
  EXPECT_EQ(ga->stop_reason(), "generations");
  EXPECT_EQ(ga->history().size(), 12u);
}

TEST(Ivakpour, StopsAtTheFitnessLimit) {
  GaOptions o = thesis_run();
  o.fitness_limit = 1.0;
  auto ga = make_optimizer(o, kCube, 3);
  drive(*ga, sphere_of);
  EXPECT_EQ(ga->stop_reason(), "fitness_limit");
  EXPECT_LE(ga->best_fitness(), 1.0);
}

TEST(Ivakpour, TheTwoElitesCarryTheBestSoTheGenerationBestNeverGetsWorse) {
  auto ga = make_optimizer(thesis_run(), kCube, 4);
  drive(*ga, [](std::span<const double> x) { return rastrigin(x); });
  const auto& h = ga->history();
  for (std::size_t g = 1; g < h.size(); ++g) EXPECT_LE(h[g].best_fitness, h[g - 1].best_fitness);
}

}  // namespace
}  // namespace gripfarm
