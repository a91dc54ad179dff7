#include "coordinator/optimizers/mutation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "coordinator/optimizers/gene_bounds.hpp"

namespace gripfarm {

MutationKind mutation_kind(const std::string& name) {
  if (name == "adaptive_feasible") return MutationKind::kAdaptiveFeasible;
  if (name == "gaussian") return MutationKind::kGaussian;
  throw std::invalid_argument("ga.mutation = " + name +
                              ": must be one of adaptive_feasible, gaussian");
}

GeneVector gaussian_mutation(const GeneVector& parent, double sigma_fraction, const Bounds& bounds,
                             Engine& engine) {
  GeneVector child = parent;
  for (std::size_t i = 0; i < child.size(); ++i) {
    child[i] += sigma_fraction * (bounds.upper[i] - bounds.lower[i]) * standard_normal(engine);
  }
  reflect_into(child, bounds);
  return child;
}

double gaussian_sigma(double scale, double shrink, int generation, int generations) {
  const double progress = static_cast<double>(generation) / static_cast<double>(generations);
  return std::max(0.0, scale * (1.0 - shrink * progress));
}

AdaptiveStep::AdaptiveStep(double initial_length, double grow, double min_length)
    : length_(initial_length), grow_(grow), min_length_(min_length) {}

void AdaptiveStep::update(int successes, int trials) {
  if (trials <= 0) return;
  const double rate = static_cast<double>(successes) / static_cast<double>(trials);
  if (rate > 0.2) length_ = std::min(1.0, length_ * grow_);
  if (rate < 0.2) length_ = std::max(min_length_, length_ / grow_);
}

GeneVector adaptive_feasible_mutation(const GeneVector& parent, double step_length,
                                      const Bounds& bounds, Engine& engine) {
  const std::size_t n = parent.size();
  // 1. A random direction (width-scaled) moving each gene with probability 1/n, at least one:
  //    few genes at a time suit separable structure and leave the other genes' progress intact.
  GeneVector direction(n, 0.0);
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (uniform01(engine) * static_cast<double>(n) < 1.0) {
      direction[i] = standard_normal(engine);
      any = true;
    }
  }
  if (!any) direction[uniform_index(engine, n)] = standard_normal(engine);
  // 2. Turn inwards what would push a gene already on its bound outwards.
  for (std::size_t i = 0; i < n; ++i) {
    if ((parent[i] <= bounds.lower[i] && direction[i] < 0) ||
        (parent[i] >= bounds.upper[i] && direction[i] > 0)) {
      direction[i] = -direction[i];
    }
  }
  // 3. A length log-uniform between the adaptive step and the full width: the adaptive step sets
  //    the finest scale searched, the occasional long jump still lets a gene change basin after
  //    the step has shrunk. Cut at the first bound along the direction.
  const double shortest = std::clamp(step_length, 1e-300, 1.0);
  double t = std::exp(uniform(engine, std::log(shortest), 0.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double move = direction[i] * (bounds.upper[i] - bounds.lower[i]);
    if (move > 0) t = std::min(t, (bounds.upper[i] - parent[i]) / move);
    if (move < 0) t = std::min(t, (bounds.lower[i] - parent[i]) / move);
  }
  GeneVector child = parent;
  for (std::size_t i = 0; i < n; ++i) {
    child[i] += t * direction[i] * (bounds.upper[i] - bounds.lower[i]);
  }
  clip_into(child, bounds);  // rounding only
  return child;
}

}  // namespace gripfarm
