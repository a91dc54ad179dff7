#pragma once
// The ask/tell bookkeeping shared by the generational optimisers (ga, ivakpour, random): a
// generation's new members are handed out in id order, results are stored by id, and the
// derived class breeds only once every member of the generation has been told, iterating in
// a fixed order, so the order results arrive in never changes the run.

#include <optional>
#include <string>
#include <vector>

#include "coordinator/optimizer.hpp"

namespace gripfarm {

/// Genes with their known fitness.
struct Scored {
  GeneVector genes;
  double fitness{0};
};

class GenerationalOptimizer : public Optimizer {
 public:
  std::vector<Individual> ask(std::size_t max_count) override;
  /// Throws std::invalid_argument for an unknown or already-told id or a non-finite fitness.
  void tell(std::uint64_t id, double fitness) override;

  bool done() const override { return !stop_reason_.empty(); }
  std::string stop_reason() const override { return stop_reason_; }
  double best_fitness() const override;
  GeneVector best_genes() const override { return best_genes_; }
  const std::vector<GenerationRecord>& history() const override { return history_; }
  std::vector<Individual> outstanding() const override;
  /// The shared bookkeeping, then the derived class's state (checkpoint_state()).
  void checkpoint(StateWriter& out) const final;
  void restore(StateReader& in) final;

 protected:
  /// The derived class's mutable state (engine, adaptive steps, ...), as in
  /// Optimizer::checkpoint().
  virtual void checkpoint_state(StateWriter& out) const = 0;
  virtual void restore_state(StateReader& in) = 0;

  /// Starts the next generation: `carried` members (elites) keep their fitness and are not asked
  /// again; `fresh` genes get new ids and are handed out by ask().
  void begin_generation(std::vector<Scored> carried, std::vector<GeneVector> fresh);

  /// Called once every fresh member of the current generation has been told, after its
  /// GenerationRecord was appended. `population` lists the carried members first, then the fresh
  /// ones in id order. Must call begin_generation() or stop().
  virtual void complete_generation(std::vector<Scored> population) = 0;

  /// Ends the run with one of the reasons of Optimizer::stop_reason().
  void stop(std::string reason) { stop_reason_ = std::move(reason); }

  /// Results told so far.
  long long evaluations() const { return evaluations_; }
  /// Generations completed so far (history().size()).
  int completed_generations() const { return static_cast<int>(history_.size()); }

 private:
  void finish_generation();

  std::vector<Scored> carried_;
  std::vector<GeneVector> fresh_;
  std::vector<std::optional<double>> fresh_fitness_;
  std::uint64_t first_id_{0};  ///< id of fresh_[0]
  std::uint64_t next_id_{0};   ///< id the next fresh member of any generation gets
  std::size_t handed_out_{0};  ///< fresh members of this generation already asked
  std::size_t told_{0};        ///< fresh members of this generation already told
  long long evaluations_{0};
  std::string stop_reason_;
  std::vector<GenerationRecord> history_;
  GeneVector best_genes_;
  std::optional<double> best_fitness_;
};

}  // namespace gripfarm
