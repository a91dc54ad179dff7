#pragma once
// Between the optimiser and the jobs: asks the optimiser for designs, answers the ones already
// known from the cache (that is how a resume replays), turns the rest into jobs (one per design,
// or one per variant with a robust objective or several objects: docs/robust.md), and tells the
// optimiser each design's score once its jobs are done.

#include <cstdint>
#include <memory>
#include <optional>
#include <unordered_map>
#include <vector>

#include "common/robust_objective.hpp"
#include "common/scenario.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/run/job_table.hpp"
#include "coordinator/run/result_cache.hpp"
#include "coordinator/run/robust_designs.hpp"
#include "coordinator/run/run_figures.hpp"

namespace gripfarm {

class DesignFeed {
 public:
  using CrashAttempts = std::unordered_map<GeneKey, int, GeneKeyHash>;
  /// `optimizer` is held by reference to its owner: a --repair resume may replace it.
  DesignFeed(const Scenario& scenario, std::unique_ptr<Optimizer>& optimizer, ResultCache& cache,
             JobTable& jobs, RunFigures& figures, const CrashAttempts& replayed_crashes);

  /// Asks the optimiser for individuals until `capacity` (at least one, or a whole population
  /// for a generational optimiser) designs are outstanding.
  void refill(std::size_t capacity);
  void submit(Individual individual);
  /// A job's final result: cached, and told to whoever waited for it.
  void finish(JobState& job, const EvalResult& result);

  /// The optimiser is being replaced (a caught liar's results withdrawn): every open job is
  /// abandoned (its waiters are the old optimiser's; the broker released them) and the designs
  /// waiting for their cases are forgotten.
  void restart();

  /// Several jobs per design (common/robust_objective.hpp).
  bool robust() const { return has_cases(scenario_); }
  /// What each variant of `design` gave, from the cache (nullopt if one is missing).
  std::optional<std::vector<VariantOutcome>> cached_variant_outcomes(const GeneVector& design) const;

 private:
  /// A job for `genes` (a design, or one variant of it), answered to `waiter` (an optimiser
  /// individual or a robust design's variant slot): at once from the cache, by a job already
  /// under way for the same genes, or by a new job.
  void submit_job(GeneVector genes, std::uint64_t waiter);
  void submit_robust_design(Individual individual);
  void tell(std::uint64_t waiter, const CachedResult& result);
  void on_variant_result(std::uint64_t waiter, const CachedResult& result);

  const Scenario& scenario_;
  std::unique_ptr<Optimizer>& optimizer_;
  ResultCache& cache_;
  JobTable& jobs_;
  RunFigures& figures_;
  const CrashAttempts& replayed_crashes_;
  RobustDesigns robust_designs_;  ///< designs awaiting their cases' results
};

}  // namespace gripfarm
