// "steady_state": the asynchronous GA.

#include "coordinator/optimizers/steady_state_ga.hpp"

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

GaOptions steady(int population, long long budget) {
  GaOptions o;
  o.algorithm = "steady_state";
  o.population_size = population;
  o.max_evaluations = budget;
  o.fitness_limit = kNoLimit;
  return o;
}

TEST(SteadyState, FindsTheOptimumOfThe8DSphereWithin1e4In5000EvaluationsWithOneOrFourWorkers) {
  for (std::size_t workers : {1u, 4u}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      auto ga = make_optimizer(steady(50, 5000), kCube, seed);
      EXPECT_EQ(drive(*ga, sphere_of, workers), 5000);
      EXPECT_LT(ga->best_fitness(), 1e-4) << workers << " workers, seed " << seed;
      EXPECT_EQ(ga->stop_reason(), "max_evaluations");
    }
  }
}

TEST(SteadyState, HandsOutRandomGenesFirstThenBreedsChildrenWithoutWaitingForAGeneration) {
  GaOptions o = steady(12, 1000);
  o.init_lower = GeneVector(8, 0.0);
  o.init_upper = GeneVector(8, 0.1);
  SteadyStateGa ga(o, kCube, 5);
  const auto first = ga.ask(15);
  ASSERT_EQ(first.size(), 15u) << "nothing told yet: the extra three are random too";
  for (const auto& ind : first) {
    for (double g : ind.genes) ASSERT_TRUE(g >= 0.0 && g <= 0.1);
  }
  ga.tell(first[0].id, 1.0);  // one result is enough to breed from
  const auto children = ga.ask(200);
  ASSERT_EQ(children.size(), 200u);
  bool left_init_range = false;
  for (const auto& ind : children) {
    for (double g : ind.genes) left_init_range |= g < 0.0 || g > 0.1;
  }
  EXPECT_TRUE(left_init_range) << "children are mutated beyond the initial range";
}

TEST(SteadyState, HandsOutExactlyTheBudgetAndIsDoneOnceEveryResultIsTold) {
  SteadyStateGa ga(steady(10, 30), kCube, 1);
  const auto all = ga.ask(100);
  ASSERT_EQ(all.size(), 30u);
  EXPECT_TRUE(ga.ask(100).empty());
  for (std::size_t k = 0; k + 1 < all.size(); ++k) ga.tell(all[k].id, 1.0);
  EXPECT_FALSE(ga.done());
  ga.tell(all.back().id, 1.0);
  EXPECT_TRUE(ga.done());
  EXPECT_EQ(ga.stop_reason(), "max_evaluations");
}

TEST(SteadyState, RecordsAGenerationEveryPopulationSizeResultsAndOneForTheRest) {
  auto ga = make_optimizer(steady(10, 35), kCube, 1);
  drive(*ga, sphere_of, 3);
  const auto& h = ga->history();
  ASSERT_EQ(h.size(), 4u);
  EXPECT_EQ(h[0].evaluations, 10);
  EXPECT_EQ(h[2].evaluations, 30);
  EXPECT_EQ(h[3].evaluations, 35);
}

TEST(SteadyState, EachResultReplacesTheWorstMemberOnlyIfItIsBetter) {
  SteadyStateGa ga(steady(3, 100), kCube, 1);
  const auto asked = ga.ask(5);
  ga.tell(asked[0].id, 5.0);
  ga.tell(asked[1].id, 3.0);
  ga.tell(asked[2].id, 4.0);
  ga.tell(asked[3].id, 6.0);  // worse than the worst: dropped
  auto fitness = [&] {
    std::vector<double> f;
    for (const auto& s : ga.population()) f.push_back(s.fitness);
    return f;
  };
  EXPECT_EQ(fitness(), (std::vector<double>{5.0, 3.0, 4.0}));
  ga.tell(asked[4].id, 1.0);  // replaces the 5
  EXPECT_EQ(fitness(), (std::vector<double>{1.0, 3.0, 4.0}));
  EXPECT_EQ(ga.population()[0].genes, asked[4].genes);
}

TEST(SteadyState, TheSameSequenceOfAsksAndTellsGivesTheSameRun) {
  auto replay = [](std::uint64_t seed) {
    SteadyStateGa ga(steady(8, 200), kCube, seed);
    std::vector<Individual> in_flight;
    std::vector<GeneVector> seen;
    int round = 0;
    while (!ga.done()) {
      for (auto& ind : ga.ask(static_cast<std::size_t>(1 + round % 3))) in_flight.push_back(ind);
      // Tell the most recent first, leave some in flight: an out-of-order, asynchronous pattern.
      const std::size_t tell = std::min<std::size_t>(in_flight.size(), 1 + round % 2);
      for (std::size_t k = 0; k < tell; ++k) {
        const Individual ind = in_flight.back();
        in_flight.pop_back();
        seen.push_back(ind.genes);
        ga.tell(ind.id, sphere(ind.genes));
      }
      if (ga.ask(0).empty() && in_flight.size() > 0 && round > 1000) break;
      ++round;
    }
    return seen;
  };
  EXPECT_EQ(replay(3), replay(3));
  EXPECT_NE(replay(3), replay(4));
}

TEST(SteadyState, StopsAtTheFitnessLimitAndStillAcceptsResultsInFlight) {
  GaOptions o = steady(20, 100000);
  o.fitness_limit = 1.0;
  SteadyStateGa ga(o, kCube, 2);
  std::vector<Individual> in_flight;
  while (!ga.done()) {
    for (auto& ind : ga.ask(4 - in_flight.size())) in_flight.push_back(ind);  // 4 workers
    const Individual ind = in_flight.front();
    in_flight.erase(in_flight.begin());
    ga.tell(ind.id, sphere(ind.genes));
  }
  EXPECT_EQ(ga.stop_reason(), "fitness_limit");
  EXPECT_LE(ga.best_fitness(), 1.0);
  EXPECT_EQ(in_flight.size(), 3u);
  for (const auto& ind : in_flight) EXPECT_NO_THROW(ga.tell(ind.id, sphere(ind.genes)));
  EXPECT_TRUE(ga.ask(4).empty());
}

TEST(SteadyState, GaussianMutationAlsoConvergesOnTheSphere) {
  GaOptions o = steady(50, 5000);
  o.mutation = "gaussian";
  auto ga = make_optimizer(o, kCube, 1);
  drive(*ga, sphere_of, 2);
  EXPECT_LT(ga->best_fitness(), 1.0);
}

}  // namespace
}  // namespace gripfarm
