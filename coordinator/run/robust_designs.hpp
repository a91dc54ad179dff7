#pragma once
// The designs of a robust or several-object run that wait for their cases (docs/robust.md): a
// design is several jobs, and is scored once every case's result is in. Pure bookkeeping, no
// socket: the coordinator submits the jobs and tells the optimiser.

#include <cstdint>
#include <map>
#include <optional>
#include <unordered_map>
#include <vector>

#include "common/robust_objective.hpp"
#include "coordinator/run/gene_key.hpp"
#include "coordinator/run/result_cache.hpp"

namespace gripfarm {

/// What a case's cached result contributes to its design's score: variant_outcome's rule on
/// the figures the cache keeps (a case's scenario has the nominal lift_safety).
VariantOutcome outcome_of(const Scenario& scenario, const CachedResult& result);

class RobustDesigns {
 public:
  /// True for the waiter ids add() hands out (optimiser individual ids never have the top bit).
  static bool is_case_waiter(std::uint64_t waiter) { return (waiter & kCaseWaiter) != 0; }

  /// `individual` waits for design `key` of `cases` cases. The first time: the waiter id of
  /// each case, in case order, to submit its job with. A design already waiting: nullopt (the
  /// individual is told with it).
  std::optional<std::vector<std::uint64_t>> add(const GeneKey& key, std::uint64_t individual,
                                                int cases);

  struct Completed {
    GeneKey key;
    std::vector<std::uint64_t> individuals;
    std::vector<VariantOutcome> outcomes;  ///< in case order
  };
  /// A case's outcome; the design once its last case is in (and it is forgotten). A second
  /// answer for a case, or one for no waiting design, is ignored.
  std::optional<Completed> record(std::uint64_t waiter, const VariantOutcome& outcome);

 private:
  /// Waiter id: the top bit, then the design, then the case (16 objects × 4096 variants fit 16
  /// bits).
  static constexpr std::uint64_t kCaseWaiter = std::uint64_t{1} << 63;
  static constexpr int kCaseBits = 16;
  static_assert(kMaxObjects * 4096 <= (std::size_t{1} << kCaseBits));

  struct Pending {
    GeneKey key;
    std::vector<std::uint64_t> individuals;
    std::vector<VariantOutcome> outcomes;
    std::vector<bool> answered;
    int missing{0};
  };
  std::unordered_map<std::uint64_t, Pending> pending_;
  std::map<GeneKey, std::uint64_t> by_key_;
  std::uint64_t next_{0};
};

}  // namespace gripfarm
