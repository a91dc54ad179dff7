#pragma once
// Parent selection. Expectation-based selectors take non-negative weights (larger = fitter);
// tournament takes the minimised fitness itself. All return indices into the population.

#include <span>
#include <vector>

#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

/// Population indices sorted best first: by fitness, ties by index.
std::vector<std::size_t> ranking(std::span<const double> fitness);

/// MATLAB's rank fitness scaling: the individual of rank r (1 = best) gets 1/sqrt(r); ties are
/// ranked by index.
std::vector<double> rank_scaled_weights(std::span<const double> fitness);

/// Weights 1/f for maximising inverse fitness (roulette of the thesis' real-coded GA). When some
/// fitness is <= 0 the values are first shifted so the best becomes a small positive number.
std::vector<double> inverse_fitness_weights(std::span<const double> fitness);

/// MATLAB's stochastic uniform selection: one random start, `count` equally spaced pointers along
/// the line of cumulative weights. Throws std::invalid_argument if no weight is positive.
std::vector<std::size_t> select_stochastic_uniform(std::span<const double> weights,
                                                   std::size_t count, Engine& engine);

/// Roulette wheel: `count` independent spins, each picking i with probability weight_i / sum.
/// Throws std::invalid_argument if no weight is positive.
std::vector<std::size_t> select_roulette(std::span<const double> weights, std::size_t count,
                                         Engine& engine);

/// The best (lowest fitness, ties by index) of `size` individuals drawn with replacement.
std::size_t select_tournament(std::span<const double> fitness, int size, Engine& engine);

}  // namespace gripfarm
