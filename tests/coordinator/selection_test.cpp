#include "coordinator/optimizers/selection.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace gripfarm {
namespace {

TEST(Selection, RankingSortsBestFirstAndBreaksTiesByIndex) {
  const std::vector<double> fitness{3.0, 1.0, 2.0, 1.0};
  EXPECT_EQ(ranking(fitness), (std::vector<std::size_t>{1, 3, 2, 0}));
}

TEST(Selection, RankScalingGivesOneOverSqrtRank) {
  const std::vector<double> fitness{30.0, 10.0, 20.0, 40.0};
  const std::vector<double> w = rank_scaled_weights(fitness);
  EXPECT_DOUBLE_EQ(w[1], 1.0);
  EXPECT_DOUBLE_EQ(w[2], 1.0 / std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(w[0], 1.0 / std::sqrt(3.0));
  EXPECT_DOUBLE_EQ(w[3], 0.5);
}

TEST(Selection, InverseFitnessWeightsPreferLowFitnessAndStayFiniteForZeroAndNegatives) {
  const std::vector<double> positive{1.0, 2.0, 4.0};
  const std::vector<double> w = inverse_fitness_weights(positive);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  EXPECT_DOUBLE_EQ(w[2], 0.25);
  for (const std::vector<double>& f : {std::vector<double>{0.0, 1.0, 2.0},
                                       std::vector<double>{-5.0, -1.0, 3.0},
                                       std::vector<double>{-2.0, -2.0}}) {
    const std::vector<double> v = inverse_fitness_weights(f);
    for (std::size_t i = 0; i < v.size(); ++i) {
      EXPECT_TRUE(std::isfinite(v[i]) && v[i] > 0);
      if (i > 0) {
        EXPECT_GE(v[i - 1], v[i]);
      }
    }
  }
}

TEST(Selection, StochasticUniformGivesEachIndividualItsExpectedCountRoundedUpOrDown) {
  const std::vector<double> weights{4.0, 2.0, 1.0, 1.0, 0.0};  // expected 8, 4, 2, 2, 0 of 16
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    Engine engine(seed);
    const auto chosen = select_stochastic_uniform(weights, 16, engine);
    std::vector<int> counts(weights.size(), 0);
    for (std::size_t i : chosen) ++counts[i];
    EXPECT_NEAR(counts[0], 8, 1);
    EXPECT_NEAR(counts[1], 4, 1);
    EXPECT_NEAR(counts[2], 2, 1);
    EXPECT_EQ(counts[4], 0) << "a zero weight is never selected";
  }
}

TEST(Selection, RouletteFrequenciesFollowTheWeights) {
  Engine engine(7);
  const std::vector<double> weights{3.0, 1.0, 0.0};
  const auto chosen = select_roulette(weights, 40000, engine);
  int first = 0;
  for (std::size_t i : chosen) {
    ASSERT_NE(i, 2u);
    first += i == 0;
  }
  EXPECT_NEAR(first / 40000.0, 0.75, 0.01);
}

TEST(Selection, SelectorsRejectWeightsWithoutAPositiveOne) {
  Engine engine(1);
  const std::vector<double> zeros{0.0, 0.0};
  EXPECT_THROW(select_roulette(zeros, 2, engine), std::invalid_argument);
  EXPECT_THROW(select_stochastic_uniform(zeros, 2, engine), std::invalid_argument);
  const std::vector<double> negative{1.0, -1.0};
  EXPECT_THROW(select_roulette(negative, 2, engine), std::invalid_argument);
}

TEST(Selection, LargeTournamentsAlmostAlwaysPickTheBestAndSizeOneIsUniform) {
  Engine engine(3);
  const std::vector<double> fitness{5.0, 4.0, 0.5, 9.0, 7.0};
  int best = 0;
  for (int k = 0; k < 1000; ++k) best += select_tournament(fitness, 20, engine) == 2;
  EXPECT_GT(best, 980);
  std::vector<int> counts(fitness.size(), 0);
  for (int k = 0; k < 50000; ++k) ++counts[select_tournament(fitness, 1, engine)];
  for (int c : counts) EXPECT_NEAR(c / 50000.0, 0.2, 0.01);
}

}  // namespace
}  // namespace gripfarm
