#include "coordinator/run/result_cache.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <new>
#include <stdexcept>

namespace gripfarm {

CachedResult CachedResult::of(const EvalResult& r) {
  CachedResult c;
  c.fitness = r.fitness;
  c.thesis_fitness = r.thesis_fitness;
  c.f_hold_n = r.f_hold_n;
  c.safety_factor = r.safety_factor;
  c.reason = r.reason;
  c.penalised = r.penalised;
  c.simulated = r.simulated;
  c.holds_2d = r.holds_2d;
  return c;
}

struct ResultCache::Entry {
  CachedResult value;
  std::uint32_t key_bytes{0};
  // the key's bytes follow the entry

  std::string_view key() const {
    return {reinterpret_cast<const char*>(this + 1), key_bytes};
  }
  /// Bytes an entry with a key of `key_bytes` takes in a block (the next one stays aligned).
  static std::size_t footprint(std::size_t key_bytes) {
    return (sizeof(Entry) + key_bytes + alignof(Entry) - 1) / alignof(Entry) * alignof(Entry);
  }
};

struct ResultCache::Block {
  /// Large enough that a block holds thousands of designs: few allocations, little slack.
  static constexpr std::size_t kBytes = 1 << 20;

  explicit Block(std::size_t bytes)
      : storage(new std::uint64_t[(bytes + 7) / 8]), capacity((bytes + 7) / 8 * 8) {}
  char* at(std::size_t offset) const { return reinterpret_cast<char*>(storage.get()) + offset; }

  std::unique_ptr<std::uint64_t[]> storage;  ///< 8-byte aligned, as an Entry needs
  std::size_t capacity;
  std::size_t begin{0};  ///< the oldest live entry
  std::size_t end{0};    ///< where the next entry goes
};

namespace {

std::size_t hash_of(std::string_view key) { return std::hash<std::string_view>{}(key); }

}  // namespace

ResultCache::ResultCache(std::size_t limit) : limit_(limit) {
  if (limit_ == 0) throw std::invalid_argument("cache limit: must be at least 1 design");
  static_assert(alignof(Entry) <= alignof(std::uint64_t));
}

ResultCache::~ResultCache() = default;

const CachedResult* ResultCache::find(std::string_view key) const {
  if (size_ == 0) return nullptr;
  const std::size_t hash = hash_of(key);
  const std::size_t mask = slots_.size() - 1;
  for (std::size_t i = hash & mask; slots_[i].entry != nullptr; i = (i + 1) & mask) {
    if (slots_[i].hash == hash && slots_[i].entry->key() == key) return &slots_[i].entry->value;
  }
  return nullptr;
}

bool ResultCache::insert(std::string_view key, const CachedResult& result) {
  if (find(key) != nullptr) return false;
  if ((size_ + 1) * 2 > slots_.size()) grow_index();
  const std::size_t bytes = Entry::footprint(key.size());
  if (blocks_.empty() || blocks_.back().capacity - blocks_.back().end < bytes)
    blocks_.emplace_back(std::max(Block::kBytes, bytes));
  Block& block = blocks_.back();
  auto* entry = new (block.at(block.end)) Entry{result, static_cast<std::uint32_t>(key.size())};
  if (!key.empty()) std::memcpy(entry + 1, key.data(), key.size());
  block.end += bytes;
  const std::size_t hash = hash_of(key);
  const std::size_t mask = slots_.size() - 1;
  std::size_t i = hash & mask;
  while (slots_[i].entry != nullptr) i = (i + 1) & mask;
  slots_[i] = Slot{entry, hash};
  ++size_;
  while (size_ > limit_) evict_oldest();
  return true;
}

std::size_t ResultCache::slot_of(const Entry* entry, std::size_t hash) const {
  const std::size_t mask = slots_.size() - 1;
  std::size_t i = hash & mask;
  while (slots_[i].entry != entry) i = (i + 1) & mask;
  return i;
}

void ResultCache::evict_oldest() {
  while (blocks_.front().begin == blocks_.front().end) blocks_.pop_front();  // emptied blocks
  Block& block = blocks_.front();
  const auto* oldest = reinterpret_cast<const Entry*>(block.at(block.begin));
  const std::size_t mask = slots_.size() - 1;
  std::size_t hole = slot_of(oldest, hash_of(oldest->key()));
  // Backward-shift deletion: every entry after the hole that may sit in it moves up, so probes
  // never meet a gap before their entry (no tombstones).
  for (std::size_t j = (hole + 1) & mask; slots_[j].entry != nullptr; j = (j + 1) & mask) {
    const std::size_t home = slots_[j].hash & mask;
    const bool stays = hole <= j ? (hole < home && home <= j) : (hole < home || home <= j);
    if (stays) continue;
    slots_[hole] = slots_[j];
    hole = j;
  }
  slots_[hole] = Slot{};
  block.begin += Entry::footprint(oldest->key_bytes);
  if (block.begin == block.end && blocks_.size() > 1) blocks_.pop_front();
  --size_;
  ++evictions_;
}

void ResultCache::grow_index() {
  std::vector<Slot> old = std::move(slots_);
  slots_.assign(std::max<std::size_t>(16, old.size() * 2), Slot{});
  const std::size_t mask = slots_.size() - 1;
  for (const Slot& s : old) {
    if (s.entry == nullptr) continue;
    std::size_t i = s.hash & mask;
    while (slots_[i].entry != nullptr) i = (i + 1) & mask;
    slots_[i] = s;
  }
}

void ResultCache::clear() {
  blocks_.clear();
  slots_.clear();
  size_ = 0;
  evictions_ = 0;
}

// ---- the checkpoint's form: count, evictions, then per entry (oldest first) the key's length
// (u32), the key, fitness, thesis_fitness, f_hold_n, safety_factor (f64), reason, flags (u8) ----

namespace {

template <typename T>
void put_raw(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <typename T>
T get_raw(const std::function<void(char*, std::size_t)>& next) {
  T v;
  next(reinterpret_cast<char*>(&v), sizeof v);
  return v;
}

/// The longest key a checkpoint may hold: far beyond any design's genes, small enough that a
/// damaged length is refused before it is allocated.
constexpr std::uint32_t kMaxKeyBytes = 1 << 16;

}  // namespace

void ResultCache::write(const std::function<void(std::string_view)>& sink) const {
  std::string out;
  out.reserve(Block::kBytes + 64);
  put_raw<std::uint64_t>(out, size_);
  put_raw<std::uint64_t>(out, static_cast<std::uint64_t>(evictions_));
  for (const Block& block : blocks_) {
    for (std::size_t at = block.begin; at < block.end;) {
      const auto* e = reinterpret_cast<const Entry*>(block.at(at));
      put_raw<std::uint32_t>(out, e->key_bytes);
      out += e->key();
      put_raw(out, e->value.fitness);
      put_raw(out, e->value.thesis_fitness);
      put_raw(out, e->value.f_hold_n);
      put_raw(out, e->value.safety_factor);
      put_raw<std::uint8_t>(out, static_cast<std::uint8_t>(e->value.reason));
      put_raw<std::uint8_t>(
          out, static_cast<std::uint8_t>((e->value.penalised ? 1 : 0) |
                                         (e->value.simulated ? 2 : 0) |
                                         (e->value.holds_2d ? 4 : 0)));
      at += Entry::footprint(e->key_bytes);
      if (out.size() >= Block::kBytes) {
        sink(out);
        out.clear();
      }
    }
  }
  if (!out.empty()) sink(out);
}

void ResultCache::write(std::string& out) const {
  write([&out](std::string_view piece) { out += piece; });
}

void ResultCache::read(const std::function<void(char*, std::size_t)>& next) {
  clear();
  const auto count = get_raw<std::uint64_t>(next);
  const auto evictions = get_raw<std::uint64_t>(next);
  // Sized once for what the bound lets stay (a damaged count cannot allocate beyond it).
  const std::size_t kept = static_cast<std::size_t>(std::min<std::uint64_t>(count, limit_));
  slots_.assign(std::max<std::size_t>(16, std::bit_ceil(kept * 2 + 1)), Slot{});
  std::string key;
  for (std::uint64_t i = 0; i < count; ++i) {
    const auto length = get_raw<std::uint32_t>(next);
    if (length > kMaxKeyBytes)
      throw std::runtime_error("cache: a key of " + std::to_string(length) + " bytes");
    key.resize(length);
    next(key.data(), length);
    CachedResult v;
    v.fitness = get_raw<double>(next);
    v.thesis_fitness = get_raw<double>(next);
    v.f_hold_n = get_raw<double>(next);
    v.safety_factor = get_raw<double>(next);
    const auto reason = get_raw<std::uint8_t>(next);
    if (reason > static_cast<std::uint8_t>(kLastReason))
      throw std::runtime_error("cache: unknown reason");
    v.reason = static_cast<Reason>(reason);
    const auto flags = get_raw<std::uint8_t>(next);
    v.penalised = (flags & 1) != 0;
    v.simulated = (flags & 2) != 0;
    v.holds_2d = (flags & 4) != 0;
    insert(key, v);
  }
  evictions_ += static_cast<long long>(evictions);
}

void ResultCache::read(std::string_view& in) {
  read([&in](char* into, std::size_t bytes) {
    if (in.size() < bytes) throw std::runtime_error("cache: data ends early");
    if (bytes > 0) std::memcpy(into, in.data(), bytes);
    in.remove_prefix(bytes);
  });
}

}  // namespace gripfarm
