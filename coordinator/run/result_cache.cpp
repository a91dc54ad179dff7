#include "coordinator/run/result_cache.hpp"

#include <cstring>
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

ResultCache::ResultCache(std::size_t limit) : limit_(limit) {
  if (limit_ == 0) throw std::invalid_argument("cache limit: must be at least 1 design");
}

const CachedResult* ResultCache::find(const GeneKey& key) const {
  const auto it = index_.find(std::string_view(key));
  return it == index_.end() ? nullptr : &it->second->value;
}

bool ResultCache::insert(const GeneKey& key, const CachedResult& result) {
  if (index_.contains(std::string_view(key))) return false;
  entries_.push_back(Entry{key, result});
  const Entry& e = entries_.back();
  index_.emplace(std::string_view(e.key), &e);
  while (entries_.size() > limit_) {
    index_.erase(std::string_view(entries_.front().key));
    entries_.pop_front();
    ++evictions_;
  }
  return true;
}

void ResultCache::clear() {
  index_.clear();
  entries_.clear();
  evictions_ = 0;
}

namespace {

template <typename T>
void put_raw(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <typename T>
T get_raw(std::string_view& in) {
  if (in.size() < sizeof(T)) throw std::runtime_error("cache: data ends early");
  T v;
  std::memcpy(&v, in.data(), sizeof v);
  in.remove_prefix(sizeof v);
  return v;
}

}  // namespace

void ResultCache::write(std::string& out) const {
  put_raw<std::uint64_t>(out, entries_.size());
  put_raw<std::uint64_t>(out, static_cast<std::uint64_t>(evictions_));
  for (const Entry& e : entries_) {
    put_raw<std::uint32_t>(out, static_cast<std::uint32_t>(e.key.size()));
    out += e.key;
    put_raw(out, e.value.fitness);
    put_raw(out, e.value.thesis_fitness);
    put_raw(out, e.value.f_hold_n);
    put_raw(out, e.value.safety_factor);
    put_raw<std::uint8_t>(out, static_cast<std::uint8_t>(e.value.reason));
    put_raw<std::uint8_t>(
        out, static_cast<std::uint8_t>((e.value.penalised ? 1 : 0) | (e.value.simulated ? 2 : 0) |
                                       (e.value.holds_2d ? 4 : 0)));
  }
}

void ResultCache::read(std::string_view& in) {
  clear();
  const auto count = get_raw<std::uint64_t>(in);
  evictions_ = static_cast<long long>(get_raw<std::uint64_t>(in));
  if (count > in.size()) throw std::runtime_error("cache: entry count larger than the data");
  index_.reserve(static_cast<std::size_t>(count));
  for (std::uint64_t i = 0; i < count; ++i) {
    const auto length = get_raw<std::uint32_t>(in);
    if (length > in.size()) throw std::runtime_error("cache: key longer than the data");
    GeneKey key(in.substr(0, length));
    in.remove_prefix(length);
    CachedResult v;
    v.fitness = get_raw<double>(in);
    v.thesis_fitness = get_raw<double>(in);
    v.f_hold_n = get_raw<double>(in);
    v.safety_factor = get_raw<double>(in);
    const auto reason = get_raw<std::uint8_t>(in);
    if (reason > static_cast<std::uint8_t>(kLastReason))
      throw std::runtime_error("cache: unknown reason");
    v.reason = static_cast<Reason>(reason);
    const auto flags = get_raw<std::uint8_t>(in);
    v.penalised = (flags & 1) != 0;
    v.simulated = (flags & 2) != 0;
    v.holds_2d = (flags & 4) != 0;
    insert(key, v);
  }
}

}  // namespace gripfarm
