#include "coordinator/optimizers/gene_bounds.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace gripfarm {

void check_bounds(const Bounds& bounds) {
  if (bounds.lower.empty() || bounds.lower.size() != bounds.upper.size()) {
    throw std::invalid_argument("bounds: lower and upper must be non-empty and of equal length (" +
                                std::to_string(bounds.lower.size()) + " vs " +
                                std::to_string(bounds.upper.size()) + ")");
  }
  for (std::size_t i = 0; i < bounds.lower.size(); ++i) {
    if (!std::isfinite(bounds.lower[i]) || !std::isfinite(bounds.upper[i]) ||
        !(bounds.lower[i] <= bounds.upper[i])) {
      throw std::invalid_argument("bounds: gene " + std::to_string(i) +
                                  " must have finite lower <= upper");
    }
  }
}

Bounds initial_range(const GaOptions& options, const Bounds& bounds) {
  if (options.init_lower.empty() && options.init_upper.empty()) return bounds;
  const std::size_t n = bounds.lower.size();
  if (options.init_lower.size() != n || options.init_upper.size() != n) {
    throw std::invalid_argument("ga.init_lower/ga.init_upper: must both hold " + std::to_string(n) +
                                " numbers");
  }
  Bounds range{GeneVector(n), GeneVector(n)};
  for (std::size_t i = 0; i < n; ++i) {
    range.lower[i] = std::max(options.init_lower[i], bounds.lower[i]);
    range.upper[i] = std::min(options.init_upper[i], bounds.upper[i]);
    if (!(range.lower[i] <= range.upper[i])) {
      throw std::invalid_argument("ga.init_lower/ga.init_upper: gene " + std::to_string(i) +
                                  " range lies outside the bounds");
    }
  }
  return range;
}

GeneVector widths(const Bounds& bounds) {
  GeneVector w(bounds.lower.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = bounds.upper[i] - bounds.lower[i];
  return w;
}

GeneVector random_point(const Bounds& range, Engine& engine) {
  GeneVector x(range.lower.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = uniform(engine, range.lower[i], range.upper[i]);
  return x;
}

void clip_into(GeneVector& genes, const Bounds& bounds) {
  for (std::size_t i = 0; i < genes.size(); ++i) {
    genes[i] = std::clamp(genes[i], bounds.lower[i], bounds.upper[i]);
  }
}

void reflect_into(GeneVector& genes, const Bounds& bounds) {
  for (std::size_t i = 0; i < genes.size(); ++i) {
    const double lo = bounds.lower[i];
    const double width = bounds.upper[i] - lo;
    if (!(width > 0)) {
      genes[i] = lo;
      continue;
    }
    // Folding onto a period of 2·width is reflection at both bounds, however far out.
    double t = std::fmod(genes[i] - lo, 2 * width);
    if (t < 0) t += 2 * width;
    genes[i] = t <= width ? lo + t : lo + 2 * width - t;
    genes[i] = std::clamp(genes[i], lo, bounds.upper[i]);  // rounding at the edges
  }
}

}  // namespace gripfarm
