#include "coordinator/optimizers/check_options.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "coordinator/optimizer.hpp"

namespace gripfarm {
namespace {

std::string message_of(const GaOptions& o) {
  try {
    check_ga_options(o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(CheckOptions, TheDefaultsAreValid) { EXPECT_EQ(message_of(GaOptions{}), ""); }

TEST(CheckOptions, MessagesNameTheKeyTheValueAndTheRule) {
  GaOptions o;
  o.elite_count = 20;
  EXPECT_EQ(message_of(o), "ga.elite_count = 20: must be >= 0 and < ga.population_size (14)");
  o = GaOptions{};
  o.algorithm = "nsga2";
  EXPECT_NE(message_of(o).find("ga.algorithm = nsga2"), std::string::npos);
  o = GaOptions{};
  o.sigma0 = 0;
  EXPECT_EQ(message_of(o), "ga.sigma0 = 0: must be in (0, 1] (a share of each gene's bound width)");
  o = GaOptions{};
  o.lambda = 1;
  EXPECT_EQ(message_of(o), "ga.lambda = 1: must be 0 (default) or >= 2");
  o = GaOptions{};
  o.max_condition = 1;
  EXPECT_NE(message_of(o).find("ga.max_condition = 1: must be > 1"), std::string::npos);
  o = GaOptions{};
  o.crossover_fraction = 1.5;
  EXPECT_NE(message_of(o).find("ga.crossover_fraction"), std::string::npos);
  o = GaOptions{};
  o.mutation = "swap";
  EXPECT_NE(message_of(o).find("ga.mutation = swap"), std::string::npos);
  o = GaOptions{};
  o.fitness_limit = std::nan("");
  EXPECT_NE(message_of(o).find("ga.fitness_limit"), std::string::npos);
}

TEST(CheckOptions, MakeOptimizerRejectsInvalidOptionsAndBounds) {
  GaOptions o;
  o.population_size = 1;
  const Bounds bounds{{0.0}, {1.0}};
  EXPECT_THROW(make_optimizer(o, bounds, 1), std::invalid_argument);
  EXPECT_THROW(make_optimizer(GaOptions{}, Bounds{{0.0, 0.0}, {1.0}}, 1), std::invalid_argument);
}

}  // namespace
}  // namespace gripfarm
