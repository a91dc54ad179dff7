#pragma once
// Mutation operators: one mutant from one parent, always inside the bounds.

#include <string>

#include "common/bounds.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

enum class MutationKind { kAdaptiveFeasible, kGaussian };

/// "adaptive_feasible" | "gaussian" (ga.mutation); throws std::invalid_argument otherwise.
MutationKind mutation_kind(const std::string& name);

/// Gaussian mutation: every gene moves by N(0, (sigma_fraction · width)²), width = upper − lower,
/// then is reflected into the bounds.
GeneVector gaussian_mutation(const GeneVector& parent, double sigma_fraction, const Bounds& bounds,
                             Engine& engine);

/// MATLAB's Gaussian sigma schedule: scale · (1 − shrink · generation / generations), never < 0.
double gaussian_sigma(double scale, double shrink, int generation, int generations);

/// The step length of adaptive-feasible mutation, as a fraction of each gene's width. After each
/// batch of mutants it grows (×grow, at most 1) when more than a fifth of them beat their parent
/// and shrinks (÷grow, at least min_length) when fewer did: Rechenberg's 1/5 success rule, in
/// MATLAB's grow-after-success, shrink-after-failure form.
class AdaptiveStep {
 public:
  explicit AdaptiveStep(double initial_length = 0.25, double grow = 2.0, double min_length = 1e-9);

  double length() const { return length_; }
  /// For restoring a checkpoint: the length a previous length() returned.
  void set_length(double length) { length_ = length; }
  /// `successes` of `trials` mutants were strictly better than their parent; no-op if trials == 0.
  void update(int successes, int trials);

 private:
  double length_;
  double grow_;
  double min_length_;
};

/// Adaptive-feasible mutation: a random direction moving each gene with probability 1/n (at least
/// one gene), a length drawn log-uniformly between `step_length` (fraction of each gene's width,
/// see AdaptiveStep) and the full width. Components that would push a gene sitting on a bound
/// outwards are turned inwards and the step is cut at the first bound it meets, so the mutant is
/// feasible by construction.
GeneVector adaptive_feasible_mutation(const GeneVector& parent, double step_length,
                                      const Bounds& bounds, Engine& engine);

}  // namespace gripfarm
