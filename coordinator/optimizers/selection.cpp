#include "coordinator/optimizers/selection.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace gripfarm {

namespace {
std::vector<double> cumulative(std::span<const double> weights) {
  std::vector<double> sums(weights.size());
  double total = 0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (!(weights[i] >= 0) || !std::isfinite(weights[i])) {
      throw std::invalid_argument("selection: weights must be finite and >= 0");
    }
    total += weights[i];
    sums[i] = total;
  }
  if (!(total > 0)) throw std::invalid_argument("selection: no positive weight");
  return sums;
}

// The first index whose cumulative weight exceeds `point` (skips zero-weight entries).
std::size_t locate(const std::vector<double>& sums, double point) {
  const auto it = std::upper_bound(sums.begin(), sums.end(), point);
  return it == sums.end() ? sums.size() - 1 : static_cast<std::size_t>(it - sums.begin());
}
}  // namespace

std::vector<std::size_t> ranking(std::span<const double> fitness) {
  std::vector<std::size_t> order(fitness.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return fitness[a] < fitness[b]; });
  return order;
}

std::vector<double> rank_scaled_weights(std::span<const double> fitness) {
  const std::vector<std::size_t> order = ranking(fitness);
  std::vector<double> weights(fitness.size());
  for (std::size_t r = 0; r < order.size(); ++r) {
    weights[order[r]] = 1.0 / std::sqrt(static_cast<double>(r + 1));
  }
  return weights;
}

std::vector<double> inverse_fitness_weights(std::span<const double> fitness) {
  if (fitness.empty()) return {};
  const auto [lo, hi] = std::minmax_element(fitness.begin(), fitness.end());
  double shift = 0;
  if (*lo <= 0) {
    // The best maps to a positive floor far below the spread, so it stays strongly preferred
    // without an infinite weight.
    const double spread = *hi - *lo;
    shift = -*lo + (spread > 0 ? 1e-3 * spread : 1.0);
  }
  std::vector<double> weights(fitness.size());
  for (std::size_t i = 0; i < fitness.size(); ++i) weights[i] = 1.0 / (fitness[i] + shift);
  return weights;
}

std::vector<std::size_t> select_stochastic_uniform(std::span<const double> weights,
                                                   std::size_t count, Engine& engine) {
  const std::vector<double> sums = cumulative(weights);
  std::vector<std::size_t> chosen(count);
  const double step = sums.back() / static_cast<double>(count);
  const double start = uniform01(engine) * step;
  for (std::size_t k = 0; k < count; ++k) {
    chosen[k] = locate(sums, start + static_cast<double>(k) * step);
  }
  return chosen;
}

std::vector<std::size_t> select_roulette(std::span<const double> weights, std::size_t count,
                                         Engine& engine) {
  const std::vector<double> sums = cumulative(weights);
  std::vector<std::size_t> chosen(count);
  for (auto& c : chosen) c = locate(sums, uniform01(engine) * sums.back());
  return chosen;
}

std::size_t select_tournament(std::span<const double> fitness, int size, Engine& engine) {
  if (fitness.empty()) throw std::invalid_argument("selection: empty population");
  std::size_t best = uniform_index(engine, fitness.size());
  for (int k = 1; k < size; ++k) {
    const std::size_t other = uniform_index(engine, fitness.size());
    if (fitness[other] < fitness[best] || (fitness[other] == fitness[best] && other < best)) {
      best = other;
    }
  }
  return best;
}

}  // namespace gripfarm
