#pragma once
// The coordinator's dedup cache: the result of each design (exact gene bits) already evaluated,
// answered without dispatch. Bounded: beyond `limit` designs the oldest entry (first inserted)
// is evicted, so the content depends only on the order results were journaled, which a resume
// reproduces (the checkpoint stores the entries in that order); an evicted design that comes
// back is simulated again. Holds what the coordinator reads of a result, not its diagnostics.
//
// Laid out flat so that a resume of a million designs restores it in a fraction of a second
// and about 150 bytes per 8-gene design (docs/journal.md, "The result cache and its bound"):
// entries (result, key length, key bytes) follow each other in large blocks, oldest first, and
// an open-addressing table of pointers to them is the index.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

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
  /// Default bound: one million designs, about 150 MB for 8 genes (docs/journal.md).
  static constexpr std::size_t kDefaultLimit = 1'000'000;

  /// limit >= 1.
  explicit ResultCache(std::size_t limit = kDefaultLimit);
  ~ResultCache();
  ResultCache(const ResultCache&) = delete;
  ResultCache& operator=(const ResultCache&) = delete;

  /// The design's result, or nullptr; valid until the next insert() or clear().
  const CachedResult* find(std::string_view key) const;
  /// Adds a design's result unless it is present (the first result wins); evicts the oldest
  /// entries beyond the limit. True when the design was not present.
  bool insert(std::string_view key, const CachedResult& result);

  /// Empties the cache (the limit stays).
  void clear();
  std::size_t size() const { return size_; }
  std::size_t limit() const { return limit_; }
  long long evictions() const { return evictions_; }

  /// Hands every entry, oldest first, in the checkpoint's binary form to `sink`, a piece at a
  /// time (docs/journal.md, "Checkpoints").
  void write(const std::function<void(std::string_view)>& sink) const;
  /// Appends the same bytes to `out`.
  void write(std::string& out) const;
  /// Replaces the content by what write() produced, pulled through `next(into, bytes)`, which
  /// fills `into` with the next `bytes` bytes or throws. Throws std::runtime_error for malformed
  /// data.
  void read(const std::function<void(char* into, std::size_t bytes)>& next);
  /// The same from `in`, advancing it.
  void read(std::string_view& in);

 private:
  struct Entry;  ///< a result, its key's length and the key bytes, in a block
  struct Block;
  struct Slot {
    const Entry* entry{nullptr};
    std::size_t hash{0};
  };

  std::size_t slot_of(const Entry* entry, std::size_t hash) const;
  void evict_oldest();
  void grow_index();

  std::size_t limit_;
  std::size_t size_{0};
  long long evictions_{0};
  std::deque<Block> blocks_;  ///< oldest first; the back one takes new entries
  std::vector<Slot> slots_;   ///< linear probing, a power of two, at most half full
};

}  // namespace gripfarm
