#pragma once
// "steady_state": an asynchronous GA that breeds a child whenever a worker is free.

#include <map>
#include <optional>
#include <vector>

#include "coordinator/optimizers/crossover.hpp"
#include "coordinator/optimizers/generational_optimizer.hpp"
#include "coordinator/optimizers/mutation.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

/// ask(n) always hands out up to n new individuals until the budget (max_evaluations, or
/// population_size · generations when 0) has been handed out; callers ask for as many as they
/// have idle workers. The first population_size are uniform in the initial range (as is any
/// asked before a single result came back); each later one is bred from the current population:
/// with probability crossover_fraction a crossover (ga.crossover) of two tournament winners,
/// otherwise a mutant (ga.mutation) of one. Each tell inserts the result into the population
/// (up to population_size members), replacing the worst member if strictly better.
/// Every population_size tells append a GenerationRecord (statistics of those results) and, for
/// adaptive-feasible mutation, update the step from how many of those mutants beat their parent.
/// Stops when all of the budget is told ("max_evaluations") or best ≤ fitness_limit
/// ("fitness_limit"); results still outstanding at that point are accepted and update the best.
/// Deterministic for a given sequence of ask and tell calls.
class SteadyStateGa final : public Optimizer {
 public:
  /// Throws std::invalid_argument for invalid options or bounds.
  SteadyStateGa(const GaOptions& options, const Bounds& bounds, std::uint64_t seed);

  std::vector<Individual> ask(std::size_t max_count) override;
  /// Throws std::invalid_argument for an unknown or already-told id or a non-finite fitness.
  void tell(std::uint64_t id, double fitness) override;
  bool done() const override { return !stop_reason_.empty(); }
  std::string stop_reason() const override { return stop_reason_; }
  double best_fitness() const override { return best_fitness_; }
  GeneVector best_genes() const override { return best_genes_; }
  const std::vector<GenerationRecord>& history() const override { return history_; }
  std::vector<Individual> outstanding() const override;
  void checkpoint(StateWriter& out) const override;
  void restore(StateReader& in) override;
  /// The current population: results in the order they entered, at most population_size.
  const std::vector<Scored>& population() const { return population_; }

 private:
  struct Pending {
    GeneVector genes;
    std::optional<double> parent_fitness;  ///< mutants only
  };

  Pending breed();
  void close_window();

  GaOptions options_;
  Bounds bounds_;
  Bounds init_;
  CrossoverKind crossover_;
  MutationKind mutation_;
  long long budget_;
  Engine engine_;
  AdaptiveStep step_;

  std::uint64_t next_id_{0};
  std::map<std::uint64_t, Pending> outstanding_;
  std::vector<Scored> population_;
  /// population_[i].fitness, side by side: breeding's tournaments and the search for the worst
  /// read these each evaluation (1,000 of them for a lab's population) without the genes.
  std::vector<double> population_fitness_;
  long long evaluations_{0};

  std::vector<double> window_;  ///< fitness of the results told since the last record
  int window_successes_{0};
  int window_mutants_{0};

  double best_fitness_;
  GeneVector best_genes_;
  std::string stop_reason_;
  std::vector<GenerationRecord> history_;
};

}  // namespace gripfarm
