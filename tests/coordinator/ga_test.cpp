// "ga": the generational, MATLAB-like GA.

#include <algorithm>
#include <limits>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"

#include "common/objectives.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/drive.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"

namespace gripfarm {
namespace {

using test::kCube;
using test::kNoLimit;
using test::rastrigin_of;
using test::sphere_of;

// The settings of the Rastrigin benchmark (docs/optimizers.md): only the budget is given, read
// like a scenario's ga section; everything else is the scenario default (elite 5 % = 10,
// crossover fraction 0.6, stochastic uniform on rank scaling, scattered crossover,
// adaptive-feasible mutation). Fitness limit -1 is never reached. 200 + 104·190 = 19,960
// evaluations.
GaOptions rastrigin_settings() {
  ConfigReader r(
      nlohmann::json{{"population_size", 200}, {"generations", 105}, {"fitness_limit", -1}}, "ga");
  GaOptions o = read_ga_options(r, 8);
  EXPECT_EQ(o.elite_count, 10);
  EXPECT_EQ(o.crossover_fraction, 0.6);
  return o;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

// The runs are deterministic (seeded, draws written out in random_draws.hpp), so the bounds below
// sit a few times above what the GA reaches (measured: sphere 8e-6 to 9e-5 over seeds 1-5;
// Rastrigin median 2.5e-6; at most 0.048 of random search's best): a weakened operator shows.
TEST(Ga, FindsTheOptimumOfThe8DSphereWithin3eMinus4In4802Evaluations) {
  GaOptions o;  // default operators and crossover fraction
  o.population_size = 50;
  o.elite_count = 2;
  o.generations = 100;
  o.fitness_limit = kNoLimit;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    auto ga = make_optimizer(o, kCube, seed);
    EXPECT_EQ(drive(*ga, sphere_of), 50 + 99 * 48);
    EXPECT_LT(ga->best_fitness(), 3e-4) << "seed " << seed;
  }
}

TEST(Ga, DefaultOperatorsReachAMedianBestOfAtMost1eMinus5On8DRastriginWith20000Evaluations) {
  std::vector<double> best;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    auto ga = make_optimizer(rastrigin_settings(), kCube, seed);
    EXPECT_LE(drive(*ga, rastrigin_of), 20000);
    best.push_back(ga->best_fitness());
  }
  EXPECT_LE(median(best), 1e-5);
}

TEST(Ga, BeatsRandomSearchOnRastriginAtEqualBudget) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    GaOptions o = rastrigin_settings();
    o.generations = 30;
    auto ga = make_optimizer(o, kCube, seed);
    const long long budget = drive(*ga, rastrigin_of);
    o.algorithm = "random";
    o.max_evaluations = budget;
    auto random = make_optimizer(o, kCube, seed);
    EXPECT_EQ(drive(*random, rastrigin_of), budget);
    EXPECT_LT(ga->best_fitness(), 0.1 * random->best_fitness()) << "seed " << seed;
  }
}

TEST(Ga, StopsAtTheFitnessLimitAndSaysSo) {
  GaOptions o;
  o.population_size = 30;
  o.generations = 1000;
  o.fitness_limit = 0.5;
  auto ga = make_optimizer(o, kCube, 3);
  drive(*ga, sphere_of);
  EXPECT_EQ(ga->stop_reason(), "fitness_limit");
  EXPECT_LE(ga->best_fitness(), 0.5);
  const auto& h = ga->history();
  ASSERT_GE(h.size(), 2u);
  EXPECT_GT(h[h.size() - 2].best_so_far, 0.5) << "it stops as soon as the limit is reached";
}

TEST(Ga, StopsWhenTheBestStallsForStallGenerationsAndSaysSo) {
  GaOptions o;
  o.population_size = 10;
  o.generations = 100;
  o.stall_generations = 6;
  o.fitness_limit = kNoLimit;
  auto ga = make_optimizer(o, kCube, 3);
  drive(*ga, [](std::span<const double>) { return 2.0; });
  EXPECT_EQ(ga->stop_reason(), "stall");
  EXPECT_EQ(ga->history().size(), 7u);  // generation 0 and six without improvement
}

TEST(Ga, StopsAfterTheConfiguredGenerationsCountingTheFirstAndSaysSo) {
  GaOptions o;
  o.population_size = 10;
  o.elite_count = 2;
  o.generations = 7;
  o.fitness_limit = kNoLimit;
  auto ga = make_optimizer(o, kCube, 3);
  EXPECT_EQ(drive(*ga, rastrigin_of), 10 + 6 * 8) << "elites are not asked again";
  EXPECT_EQ(ga->stop_reason(), "generations");
  EXPECT_EQ(ga->history().size(), 7u);
}

TEST(Ga, ElitesSurviveSoTheBestOfAGenerationNeverGetsWorse) {
  GaOptions o;
  o.population_size = 20;
  o.elite_count = 1;
  o.generations = 40;
  o.fitness_limit = kNoLimit;
  auto ga = make_optimizer(o, kCube, 5);
  drive(*ga, rastrigin_of);
  const auto& h = ga->history();
  for (std::size_t g = 1; g < h.size(); ++g) EXPECT_LE(h[g].best_fitness, h[g - 1].best_fitness);
}

// Every selection × crossover × mutation combination is wired up and makes progress on sphere.
class GaOperators
    : public ::testing::TestWithParam<std::tuple<std::string, std::string, std::string>> {};

TEST_P(GaOperators, ImprovesTheSphereManyfoldOverRandomStartsWithin2500Evaluations) {
  GaOptions o;
  std::tie(o.selection, o.crossover, o.mutation) = GetParam();
  o.population_size = 40;
  o.elite_count = 2;
  o.generations = 66;  // 40 + 65·38 = 2510
  o.fitness_limit = kNoLimit;
  auto ga = make_optimizer(o, kCube, 21);
  drive(*ga, sphere_of);
  // The first generation's best of 40 random points is around 30; mean of a point is 69.9.
  // MATLAB's Gaussian default (sigma = the whole width, shrinking linearly) is far cruder than
  // adaptive-feasible, hence the weaker demand.
  const double factor = o.mutation == "gaussian" ? 5 : 100;
  EXPECT_LT(ga->best_fitness(), ga->history().front().best_fitness / factor)
      << "best " << ga->best_fitness() << " from " << ga->history().front().best_fitness;
  for (double g : ga->best_genes()) {
    EXPECT_GE(g, -5.12);
    EXPECT_LE(g, 5.12);
  }
}

INSTANTIATE_TEST_SUITE_P(AllCombinations, GaOperators,
                         ::testing::Combine(::testing::Values("stochastic_uniform", "tournament",
                                                              "roulette"),
                                            ::testing::Values("scattered", "intermediate", "blend"),
                                            ::testing::Values("adaptive_feasible", "gaussian")));

}  // namespace
}  // namespace gripfarm
