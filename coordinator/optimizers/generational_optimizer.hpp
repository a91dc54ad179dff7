#pragma once
// The ask/tell bookkeeping shared by the generational optimisers (ga, ivakpour, random): a
// generation's new members are handed out in id order, results are stored by id, and the
// derived class breeds only once every member of the generation has been told, iterating in
// a fixed order, so the order results arrive in never changes the run. An optimiser that asks
// ahead (cmaes_overlap) may begin the next generation while the current one is still out: the
// generations then complete strictly in the order they began, whatever order results arrive in.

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
  /// True for an optimiser that begins generations while earlier ones are still out; only its
  /// state holds the generations begun ahead (so the others' checkpoints keep their format).
  virtual bool asks_ahead() const { return false; }
  /// The derived class's mutable state (engine, adaptive steps, ...), as in
  /// Optimizer::checkpoint().
  virtual void checkpoint_state(StateWriter& out) const = 0;
  virtual void restore_state(StateReader& in) = 0;

  /// Starts the next generation: `carried` members (elites) keep their fitness and are not asked
  /// again; `fresh` genes get new ids and are handed out by ask(), after those of every
  /// generation begun before it. With asks_ahead(), it may be called while one is still out.
  void begin_generation(std::vector<Scored> carried, std::vector<GeneVector> fresh);

  /// Called once every fresh member of the oldest generation still out has been told, after its
  /// GenerationRecord was appended. `population` lists the carried members first, then the fresh
  /// ones in id order. Must call begin_generation() or stop(), unless a generation begun ahead is
  /// still out.
  virtual void complete_generation(std::vector<Scored> population) = 0;

  /// Ends the run with one of the reasons of Optimizer::stop_reason().
  void stop(std::string reason) { stop_reason_ = std::move(reason); }

  /// Results told so far.
  long long evaluations() const { return evaluations_; }
  /// Fresh members of the generations still out not yet told (handed out or not).
  long long untold() const;
  /// Generations completed so far (history().size()).
  int completed_generations() const { return static_cast<int>(history_.size()); }

 private:
  /// A generation begun while the current one was still out (asks_ahead()).
  struct Ahead {
    std::vector<Scored> carried;
    std::vector<GeneVector> fresh;
    std::vector<std::optional<double>> fitness;
    std::uint64_t first_id{0};
    std::size_t handed_out{0};
    std::size_t told{0};
  };

  void finish_generation();
  /// The oldest generation begun ahead becomes the current one.
  void promote_ahead();

  // The current generation: the oldest one still out.
  std::vector<Scored> carried_;
  std::vector<GeneVector> fresh_;
  std::vector<std::optional<double>> fresh_fitness_;
  std::uint64_t first_id_{0};  ///< id of fresh_[0]
  std::uint64_t next_id_{0};   ///< id the next fresh member of any generation gets
  std::size_t handed_out_{0};  ///< fresh members of this generation already asked
  std::size_t told_{0};        ///< fresh members of this generation already told
  std::vector<Ahead> ahead_;   ///< generations begun after the current one, oldest first
  long long evaluations_{0};
  std::string stop_reason_;
  std::vector<GenerationRecord> history_;
  GeneVector best_genes_;
  std::optional<double> best_fitness_;
};

}  // namespace gripfarm
