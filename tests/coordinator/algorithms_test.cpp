// The table of optimisers (coordinator/optimizers/algorithms.hpp): every name it lists builds an
// optimiser of the supply it claims, the scenario reader accepts exactly its names, and an
// unknown name is refused with the list.

#include "coordinator/optimizers/algorithms.hpp"

#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "common/scenario.hpp"
#include "coordinator/optimizers/check_options.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"

namespace gripfarm {
namespace {

using test::kCube;

GaOptions options_for(std::string_view algorithm) {
  GaOptions o;
  o.algorithm = std::string(algorithm);
  o.population_size = 6;
  o.elite_count = 1;
  o.generations = 3;
  o.lambda = 6;
  return o;
}

std::string invalid_argument_of(void (*call)()) {
  try {
    call();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Algorithms, TheTableListsTheNamesTheScenarioReaderAcceptsInItsOrder) {
  ASSERT_EQ(algorithms().size(), kAlgorithmNames.size());
  for (std::size_t i = 0; i < kAlgorithmNames.size(); ++i) {
    EXPECT_EQ(algorithms()[i].name, kAlgorithmNames[i]);
    const Scenario s = parse_scenario(
        {{"objective", "sphere"}, {"ga", {{"algorithm", std::string(kAlgorithmNames[i])}}}});
    EXPECT_EQ(s.ga.algorithm, kAlgorithmNames[i]);
  }
}

TEST(Algorithms, EveryListedNameBuildsAnOptimizerThatHandsOutIndividuals) {
  for (const Algorithm& a : algorithms()) {
    const std::unique_ptr<Optimizer> optimizer = make_optimizer(options_for(a.name), kCube, 1);
    ASSERT_NE(optimizer, nullptr) << a.name;
    EXPECT_FALSE(optimizer->ask(1).empty()) << a.name;
    EXPECT_EQ(&algorithm_named(a.name), &a);
  }
}

TEST(Algorithms, EveryOneDescribesItselfInOneLine) {
  for (const Algorithm& a : algorithms()) {
    EXPECT_FALSE(a.description.empty()) << a.name;
    EXPECT_EQ(a.description.find('\n'), std::string_view::npos) << a.name;
  }
}

// A generational optimiser hands out its generation and then waits for its results; an
// overlapping one hands out the next generation too, then waits; a continuous one hands out
// another individual whenever asked (until its budget is out).
TEST(Algorithms, TheSupplyIsHowTheOptimizerHandsOutIndividuals) {
  for (const Algorithm& a : algorithms()) {
    const std::unique_ptr<Optimizer> optimizer = make_optimizer(options_for(a.name), kCube, 1);
    const std::vector<Individual> first = optimizer->ask(6);
    ASSERT_FALSE(first.empty()) << a.name;
    const bool more_before_any_result = !optimizer->ask(1).empty();
    EXPECT_EQ(more_before_any_result, a.supply != Supply::kGenerations) << a.name;
    (void)optimizer->ask(first.size() - 1);  // the rest of a second generation
    const bool a_third_before_any_result = !optimizer->ask(1).empty();
    EXPECT_EQ(a_third_before_any_result, a.supply == Supply::kContinuous) << a.name;
  }
  EXPECT_EQ(algorithm_named("steady_state").supply, Supply::kContinuous);
}

TEST(Algorithms, AnUnknownNameIsRefusedWithTheListOfNames) {
  const std::string expected =
      "ga.algorithm = nsga2: must be one of ga, ivakpour, random, steady_state, cmaes, "
      "cmaes_overlap";
  EXPECT_EQ(invalid_argument_of([] { (void)algorithm_named("nsga2"); }), expected);
  EXPECT_EQ(invalid_argument_of([] { check_ga_options(options_for("nsga2")); }), expected);
  EXPECT_EQ(invalid_argument_of([] { (void)make_optimizer(options_for("nsga2"), kCube, 1); }),
            expected);
  EXPECT_EQ(invalid_argument_of([] {
              (void)parse_scenario({{"objective", "sphere"}, {"ga", {{"algorithm", "nsga2"}}}});
            }),
            "ga.algorithm = \"nsga2\": must be one of ga|ivakpour|random|steady_state|cmaes|"
            "cmaes_overlap");
}

}  // namespace
}  // namespace gripfarm
