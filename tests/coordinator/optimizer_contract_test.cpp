// The ask/tell contract every optimiser made by make_optimizer keeps.

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "common/objectives.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/drive.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {
namespace {

using test::kCube;
using test::rastrigin_of;

GaOptions small_run(const std::string& algorithm) {
  GaOptions o;
  o.algorithm = algorithm;
  o.population_size = 12;
  o.elite_count = 2;
  o.generations = 25;
  o.lambda = 12;  // cmaes: generations of 12 like the others
  o.fitness_limit = -std::numeric_limits<double>::infinity();
  return o;
}

// Asks in batches of `batch`, tells each batch in an order shuffled by `shuffle_seed` (0: ask
// order), and records every individual handed out.
std::vector<Individual> run(Optimizer& optimizer, std::size_t batch, std::uint64_t shuffle_seed) {
  Engine shuffle(shuffle_seed);
  std::vector<Individual> all;
  while (!optimizer.done()) {
    std::vector<Individual> asked = optimizer.ask(batch);
    if (asked.empty()) throw std::logic_error("optimiser waits although everything was told");
    all.insert(all.end(), asked.begin(), asked.end());
    if (shuffle_seed != 0) {
      for (std::size_t i = asked.size(); i > 1; --i) {
        std::swap(asked[i - 1], asked[uniform_index(shuffle, i)]);
      }
    }
    for (const Individual& ind : asked) optimizer.tell(ind.id, rastrigin_of(ind.genes));
  }
  return all;
}

// Steady-state is driven with a few workers' worth at a time, the others take whole generations.
std::size_t batch_for(const std::string& algorithm) {
  return algorithm == "steady_state" ? 3 : std::numeric_limits<std::size_t>::max();
}

class OptimizerContract : public ::testing::TestWithParam<std::string> {};

TEST_P(OptimizerContract, IdsAreUniqueAndIncreaseInAskOrder) {
  auto optimizer = make_optimizer(small_run(GetParam()), kCube, 4);
  const std::vector<Individual> all = run(*optimizer, batch_for(GetParam()), 0);
  ASSERT_FALSE(all.empty());
  for (std::size_t i = 1; i < all.size(); ++i) EXPECT_LT(all[i - 1].id, all[i].id);
}

TEST_P(OptimizerContract, EveryGeneStaysInsideTheBoundsEvenWithAnInitRangeReachingOutside) {
  GaOptions o = small_run(GetParam());
  o.init_lower = GeneVector(8, -40.0);
  o.init_upper = GeneVector(8, 2.0);
  const Bounds lopsided{GeneVector(8, -1.0), GeneVector(8, 5.12)};
  auto optimizer = make_optimizer(o, lopsided, 5);
  const std::vector<Individual> all = run(*optimizer, batch_for(GetParam()), 0);
  for (std::size_t k = 0; k < all.size(); ++k) {
    for (std::size_t i = 0; i < 8; ++i) {
      ASSERT_GE(all[k].genes[i], -1.0) << "individual " << all[k].id;
      ASSERT_LE(all[k].genes[i], 5.12) << "individual " << all[k].id;
      // The first population comes from the clipped init range [-1, 2] (cmaes: only its mean).
      if (k < 12 && GetParam().rfind("cmaes", 0) != 0) {
        ASSERT_LE(all[k].genes[i], 2.0);
      }
    }
  }
}

TEST_P(OptimizerContract, AnInitRangeEntirelyOutsideTheBoundsIsRejected) {
  GaOptions o = small_run(GetParam());
  o.init_lower = GeneVector(8, 6.0);
  o.init_upper = GeneVector(8, 7.0);
  EXPECT_THROW(make_optimizer(o, kCube, 1), std::invalid_argument);
}

TEST_P(OptimizerContract, TellingAnUnknownIdTwiceOrANonFiniteFitnessThrows) {
  auto optimizer = make_optimizer(small_run(GetParam()), kCube, 6);
  const std::vector<Individual> asked = optimizer->ask(4);
  ASSERT_EQ(asked.size(), 4u);
  EXPECT_THROW(optimizer->tell(asked.back().id + 100, 1.0), std::invalid_argument);
  EXPECT_THROW(optimizer->tell(asked[0].id, std::nan("")), std::invalid_argument);
  EXPECT_THROW(optimizer->tell(asked[0].id, std::numeric_limits<double>::infinity()),
               std::invalid_argument);
  optimizer->tell(asked[0].id, 1.0);  // the rejected tells left it awaiting its result
  EXPECT_THROW(optimizer->tell(asked[0].id, 1.0), std::invalid_argument);
}

TEST_P(OptimizerContract, TheSameSeedGivesBitIdenticalRunsAndAnotherSeedADifferentOne) {
  auto a = make_optimizer(small_run(GetParam()), kCube, 42);
  auto b = make_optimizer(small_run(GetParam()), kCube, 42);
  auto c = make_optimizer(small_run(GetParam()), kCube, 43);
  run(*a, batch_for(GetParam()), 0);
  run(*b, batch_for(GetParam()), 0);
  run(*c, batch_for(GetParam()), 0);
  EXPECT_EQ(a->best_genes(), b->best_genes());
  EXPECT_EQ(a->best_fitness(), b->best_fitness());
  EXPECT_EQ(a->history().size(), b->history().size());
  EXPECT_NE(a->best_genes(), c->best_genes());
}

TEST_P(OptimizerContract, HistoryCountsEvaluationsAndTracksTheBestSoFar) {
  auto optimizer = make_optimizer(small_run(GetParam()), kCube, 8);
  const std::vector<Individual> all = run(*optimizer, batch_for(GetParam()), 0);
  const auto& h = optimizer->history();
  ASSERT_FALSE(h.empty());
  for (std::size_t g = 0; g < h.size(); ++g) {
    EXPECT_EQ(h[g].generation, static_cast<int>(g));
    EXPECT_LE(h[g].best_fitness, h[g].mean_fitness);
    EXPECT_LE(h[g].mean_fitness, h[g].worst_fitness);
    EXPECT_LE(h[g].best_so_far, h[g].best_fitness);
    EXPECT_EQ(rastrigin_of(h[g].best_genes), h[g].best_so_far);
    if (g > 0) {
      EXPECT_LE(h[g].best_so_far, h[g - 1].best_so_far);
      EXPECT_GT(h[g].evaluations, h[g - 1].evaluations);
    }
  }
  EXPECT_EQ(h.back().evaluations, static_cast<long long>(all.size()));
  EXPECT_EQ(h.back().best_so_far, optimizer->best_fitness());
  EXPECT_EQ(optimizer->best_genes(), h.back().best_genes);
  EXPECT_TRUE(optimizer->ask(10).empty()) << "a finished run hands out nothing";
}

TEST_P(OptimizerContract, ARunningOptimiserReportsNoStopReason) {
  auto optimizer = make_optimizer(small_run(GetParam()), kCube, 9);
  EXPECT_FALSE(optimizer->done());
  EXPECT_EQ(optimizer->stop_reason(), "");
  EXPECT_EQ(optimizer->best_fitness(), std::numeric_limits<double>::infinity());
}

INSTANTIATE_TEST_SUITE_P(AllAlgorithms, OptimizerContract,
                         ::testing::Values("ga", "ivakpour", "random", "steady_state", "cmaes",
                                           "cmaes_overlap"));

// Generational runs breed only once a whole generation is told, by id: the order results
// arrive in cannot matter.
class GenerationalContract : public ::testing::TestWithParam<std::string> {};

TEST_P(GenerationalContract, TellingEachGenerationInShuffledOrderGivesTheIdenticalRun) {
  auto in_order = make_optimizer(small_run(GetParam()), kCube, 11);
  auto shuffled = make_optimizer(small_run(GetParam()), kCube, 11);
  const auto a = run(*in_order, std::numeric_limits<std::size_t>::max(), 0);
  const auto b = run(*shuffled, 5, 99);  // partial asks, shuffled tells
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].id, b[k].id);
    ASSERT_EQ(a[k].genes, b[k].genes);
  }
  EXPECT_EQ(in_order->best_genes(), shuffled->best_genes());
  ASSERT_EQ(in_order->history().size(), shuffled->history().size());
  for (std::size_t g = 0; g < in_order->history().size(); ++g) {
    EXPECT_EQ(in_order->history()[g].mean_fitness, shuffled->history()[g].mean_fitness);
  }
}

TEST_P(GenerationalContract, NothingNewIsHandedOutUntilTheWholeGenerationIsTold) {
  auto optimizer = make_optimizer(small_run(GetParam()), kCube, 12);
  const std::vector<Individual> first = optimizer->ask(1000);
  EXPECT_EQ(first.size(), 12u);
  for (std::size_t k = 0; k + 1 < first.size(); ++k) optimizer->tell(first[k].id, 1.0);
  EXPECT_TRUE(optimizer->ask(1000).empty());
  optimizer->tell(first.back().id, 1.0);
  EXPECT_FALSE(optimizer->ask(1000).empty());
}

INSTANTIATE_TEST_SUITE_P(GenerationalAlgorithms, GenerationalContract,
                         ::testing::Values("ga", "ivakpour", "random", "cmaes"));

// An overlapping optimiser also uses its generations whole and in order, so the order results
// arrive in cannot matter either (cmaes_overlap_test.cpp checks any number of slots).
TEST(OverlappingContract, TellingInShuffledOrderAcrossBothGenerationsGivesTheIdenticalRun) {
  auto in_order = make_optimizer(small_run("cmaes_overlap"), kCube, 11);
  auto shuffled = make_optimizer(small_run("cmaes_overlap"), kCube, 11);
  const auto a = run(*in_order, std::numeric_limits<std::size_t>::max(), 0);
  const auto b = run(*shuffled, 17, 99);  // asks spanning both generations, shuffled tells
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].id, b[k].id);
    ASSERT_EQ(a[k].genes, b[k].genes);
  }
  EXPECT_EQ(in_order->best_genes(), shuffled->best_genes());
  EXPECT_EQ(in_order->history().size(), shuffled->history().size());
}

}  // namespace
}  // namespace gripfarm
