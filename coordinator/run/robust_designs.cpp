#include "coordinator/run/robust_designs.hpp"

#include "common/lift_verdict.hpp"

namespace gripfarm {

VariantOutcome outcome_of(const Scenario& scenario, const CachedResult& r) {
  return VariantOutcome{r.penalised ? 0.0 : r.safety_factor,
                        lifts(scenario, r.penalised, r.safety_factor, r.fitness), r.fitness,
                        r.penalised, r.reason};
}

std::optional<std::vector<std::uint64_t>> RobustDesigns::add(const GeneKey& key,
                                                             std::uint64_t individual, int cases) {
  if (const auto it = by_key_.find(key); it != by_key_.end()) {
    pending_.at(it->second).individuals.push_back(individual);
    return std::nullopt;
  }
  const std::uint64_t d = next_++;
  Pending p;
  p.key = key;
  p.individuals.push_back(individual);
  p.outcomes.resize(static_cast<std::size_t>(cases));
  p.answered.assign(static_cast<std::size_t>(cases), false);
  p.missing = cases;
  by_key_.emplace(key, d);
  pending_.emplace(d, std::move(p));
  std::vector<std::uint64_t> waiters;
  for (int k = 0; k < cases; ++k)
    waiters.push_back(kCaseWaiter | (d << kCaseBits) | static_cast<std::uint64_t>(k));
  return waiters;
}

std::optional<RobustDesigns::Completed> RobustDesigns::record(std::uint64_t waiter,
                                                              const VariantOutcome& outcome) {
  const std::uint64_t d = (waiter & ~kCaseWaiter) >> kCaseBits;
  const auto k = static_cast<std::size_t>(waiter & ((std::uint64_t{1} << kCaseBits) - 1));
  const auto it = pending_.find(d);
  if (it == pending_.end() || k >= it->second.answered.size() || it->second.answered[k])
    return std::nullopt;
  Pending& p = it->second;
  p.answered[k] = true;
  p.outcomes[k] = outcome;
  if (--p.missing > 0) return std::nullopt;
  Completed done{std::move(p.key), std::move(p.individuals), std::move(p.outcomes)};
  by_key_.erase(done.key);
  pending_.erase(it);
  return done;
}

}  // namespace gripfarm
