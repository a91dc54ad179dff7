#pragma once
// The coordinator's dedup cache: the result of each design (exact gene bits) already evaluated,
// answered without dispatch. Bounded: beyond `limit` designs the oldest entry (first inserted)
// is evicted, so the content depends only on the order results were journaled, which a resume
// reproduces (the checkpoint stores the entries in that order); an evicted design that comes
// back is simulated again. Holds what the coordinator reads of a result, not its diagnostics.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <unordered_map>

#include "common/eval_result.hpp"
#include "coordinator/run/gene_key.hpp"

namespace gripfarm {

/// What the coordinator keeps of one result: the fitness told, the status and reason for the
/// counters and result.json, and what result.json reports of the best gripper design.
struct CachedResult {
  double fitness{0};
  double thesis_fitness{0};
  double f_hold_n{0};
  double safety_factor{0};
  Reason reason{Reason::kNone};
  bool penalised{false};
  bool simulated{false};
  bool holds_2d{false};

  static CachedResult of(const EvalResult& r);
};

class ResultCache {
 public:
  /// Default bound: one million designs, about 200 MB for 8 genes (docs/journal.md).
  static constexpr std::size_t kDefaultLimit = 1'000'000;

  /// limit >= 1.
  explicit ResultCache(std::size_t limit = kDefaultLimit);
  ResultCache(const ResultCache&) = delete;
  ResultCache& operator=(const ResultCache&) = delete;

  const CachedResult* find(const GeneKey& key) const;
  /// Adds a design's result unless it is present (the first result wins); evicts the oldest
  /// entries beyond the limit. True when the design was not present.
  bool insert(const GeneKey& key, const CachedResult& result);

  /// Empties the cache (the limit stays).
  void clear();
  std::size_t size() const { return entries_.size(); }
  std::size_t limit() const { return limit_; }
  long long evictions() const { return evictions_; }

  /// Appends every entry, oldest first, in a binary form read() takes back.
  void write(std::string& out) const;
  /// Replaces the content by what write() produced at `in`, advancing it. Throws
  /// std::runtime_error for malformed data.
  void read(std::string_view& in);

 private:
  struct Entry {
    GeneKey key;
    CachedResult value;
  };
  std::size_t limit_;
  long long evictions_{0};
  std::deque<Entry> entries_;  ///< insertion order; deque keeps addresses stable
  std::unordered_map<std::string_view, const Entry*> index_;
};

}  // namespace gripfarm
