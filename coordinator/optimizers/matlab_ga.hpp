#pragma once
// "ga": a generational GA modelled on MATLAB's ga (Global Optimization Toolbox).

#include <vector>

#include "coordinator/optimizers/crossover.hpp"
#include "coordinator/optimizers/generational_optimizer.hpp"
#include "coordinator/optimizers/mutation.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

/// Each generation after the first (population_size random genes in the initial range):
///  1. rank the population; the elite_count best pass unchanged and are not re-evaluated;
///  2. of the other children, round(crossover_fraction · n) come from crossover, the rest from
///     mutation; their parents are selected in one draw (stochastic_uniform or roulette on
///     rank-scaled fitness 1/sqrt(rank), or tournament) and shuffled, as MATLAB does;
///  3. stop when best ≤ fitness_limit ("fitness_limit"), when the best improved by less than
///     function_tolerance · max(1, |best|) over stall_generations generations ("stall"), or after
///     `generations` generations, the initial one included ("generations").
/// Adaptive-feasible mutation updates its step once per generation from how many of the
/// previous generation's mutants beat their parent.
class MatlabGa final : public GenerationalOptimizer {
 public:
  /// Throws std::invalid_argument for invalid options or bounds.
  MatlabGa(const GaOptions& options, const Bounds& bounds, std::uint64_t seed);

 private:
  void complete_generation(std::vector<Scored> population) override;
  void checkpoint_state(StateWriter& out) const override;
  void restore_state(StateReader& in) override;
  std::vector<std::size_t> select_parents(const std::vector<double>& fitness, std::size_t count);

  GaOptions options_;
  Bounds bounds_;
  CrossoverKind crossover_;
  MutationKind mutation_;
  Engine engine_;
  AdaptiveStep step_;
  /// For the mutants of the current generation: index in the population passed to
  /// complete_generation() and the fitness of their parent.
  std::size_t first_mutant_{0};
  std::vector<double> mutant_parent_fitness_;
};

}  // namespace gripfarm
