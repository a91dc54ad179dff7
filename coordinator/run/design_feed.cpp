#include "coordinator/run/design_feed.hpp"

#include <algorithm>

#include "common/protocol.hpp"
#include "coordinator/optimizers/algorithms.hpp"
#include "coordinator/run/gene_key.hpp"

namespace gripfarm {

DesignFeed::DesignFeed(const Scenario& scenario, std::unique_ptr<Optimizer>& optimizer,
                       ResultCache& cache, JobTable& jobs, RunFigures& figures,
                       const CrashAttempts& replayed_crashes)
    : scenario_(scenario),
      optimizer_(optimizer),
      cache_(cache),
      jobs_(jobs),
      figures_(figures),
      replayed_crashes_(replayed_crashes) {}

void DesignFeed::refill(std::size_t capacity) {
  const bool steady = algorithm_named(scenario_.ga.algorithm).supply == Supply::kContinuous;
  while (!optimizer_->done()) {
    const std::size_t target =
        steady ? std::max<std::size_t>(capacity, 1)
               : std::max(capacity, static_cast<std::size_t>(scenario_.ga.population_size));
    if (jobs_.active_count() >= target) return;
    std::vector<Individual> asked = optimizer_->ask(target - jobs_.active_count());
    if (asked.empty()) return;
    for (auto& ind : asked) submit(std::move(ind));
  }
}

void DesignFeed::submit(Individual ind) {
  if (robust()) {
    submit_robust_design(std::move(ind));
  } else {
    submit_job(std::move(ind.genes), ind.id);
  }
}

void DesignFeed::submit_job(GeneVector genes, std::uint64_t waiter) {
  GeneKey key = gene_key(genes);
  if (const CachedResult* hit = cache_.find(key)) {
    tell(waiter, *hit);
    return;
  }
  if (const auto active = jobs_.active(key)) {
    jobs_.add_waiter(*active, waiter);
    return;
  }
  const auto crashes = replayed_crashes_.find(key);  // the crash limit survives a resume
  std::string genes_json = genes_to_json_text(genes);
  jobs_.create(std::move(key), std::move(genes), std::move(genes_json),
               crashes == replayed_crashes_.end() ? 0 : crashes->second, waiter);
}

void DesignFeed::finish(JobState& job, const EvalResult& result) {
  const std::vector<std::uint64_t> waiters = jobs_.finish(job);
  const CachedResult cached = CachedResult::of(result);
  if (cache_.insert(job.key, cached)) ++figures_.unique_designs;
  for (std::uint64_t waiter : waiters) tell(waiter, cached);
}

void DesignFeed::restart() {
  for (auto& [id, job] : jobs_.all())
    if (!job.done) jobs_.finish(job);
  robust_designs_ = RobustDesigns{};
}

void DesignFeed::tell(std::uint64_t waiter, const CachedResult& result) {
  figures_.count_told(result);
  if (RobustDesigns::is_case_waiter(waiter)) {
    on_variant_result(waiter, result);
    return;
  }
  optimizer_->tell(waiter, result.fitness);
  ++figures_.told;
}

// ---- the robust objective and several objects: a design is several jobs (docs/robust.md) ----

void DesignFeed::submit_robust_design(Individual ind) {
  GeneKey key = gene_key(ind.genes);
  if (const CachedResult* hit = cache_.find(key)) {  // its score, once every case was in
    tell(ind.id, *hit);
    return;
  }
  const auto waiters = robust_designs_.add(key, ind.id, cases_per_design(scenario_));
  if (!waiters) return;  // already waiting: told with it
  // Cases answered from the cache (a resume) can complete the design inside this loop.
  for (std::size_t k = 0; k < waiters->size(); ++k)
    submit_job(variant_job_inputs(ind.genes, static_cast<int>(k)), (*waiters)[k]);
}

void DesignFeed::on_variant_result(std::uint64_t waiter, const CachedResult& result) {
  const auto done = robust_designs_.record(waiter, outcome_of(scenario_, result));
  if (!done) return;
  const CachedResult cached = CachedResult::of(design_score(scenario_, done->outcomes).result);
  cache_.insert(done->key, cached);
  for (std::uint64_t individual : done->individuals) tell(individual, cached);
}

std::optional<std::vector<VariantOutcome>> DesignFeed::cached_variant_outcomes(
    const GeneVector& design) const {
  std::vector<VariantOutcome> outcomes;
  for (int k = 0; k < cases_per_design(scenario_); ++k) {
    const CachedResult* hit = cache_.find(gene_key(variant_job_inputs(design, k)));
    if (hit == nullptr) return std::nullopt;
    outcomes.push_back(outcome_of(scenario_, *hit));
  }
  return outcomes;
}

}  // namespace gripfarm
