// The result cache's flat layout (coordinator/run/result_cache.hpp): the bound evicts the oldest
// across many blocks and probe chains, keys of any length coexist, and the checkpoint's form
// streams out and back in pieces to the same content.

#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "coordinator/run/result_cache.hpp"

namespace gripfarm {
namespace {

GeneKey key_of(int i, std::size_t genes = 8) {
  std::vector<double> g(genes);
  for (std::size_t k = 0; k < genes; ++k) g[k] = i * 0.001 + static_cast<double>(k);
  return gene_key(g);
}

CachedResult result_of(int i) {
  CachedResult r;
  r.fitness = i + 0.5;
  r.thesis_fitness = i * 2.0;
  r.f_hold_n = i * 0.25;
  r.safety_factor = 1.0 / (i + 1);
  r.reason = i % 3 == 0 ? Reason::kNoGrip : Reason::kNone;
  r.penalised = i % 3 == 0;
  r.simulated = i % 2 == 0;
  r.holds_2d = i % 5 == 0;
  return r;
}

bool same(const CachedResult& a, const CachedResult& b) {
  const auto bits = [](double x) {
    std::uint64_t u;
    std::memcpy(&u, &x, sizeof u);
    return u;
  };
  return bits(a.fitness) == bits(b.fitness) && bits(a.thesis_fitness) == bits(b.thesis_fitness) &&
         bits(a.f_hold_n) == bits(b.f_hold_n) && bits(a.safety_factor) == bits(b.safety_factor) &&
         a.reason == b.reason && a.penalised == b.penalised && a.simulated == b.simulated &&
         a.holds_2d == b.holds_2d;
}

TEST(ResultCacheLayout, KeepsExactlyTheNewestDesignsOfABoundFarBelowWhatPassedThrough) {
  // 30,000 designs of 112 bytes each fill several 1 MiB blocks; a bound of 10,007 (not a
  // power of two) evicts 19,993 of them through the index's probe chains.
  constexpr int kDesigns = 30'000;
  constexpr std::size_t kBound = 10'007;
  ResultCache cache(kBound);
  for (int i = 0; i < kDesigns; ++i) ASSERT_TRUE(cache.insert(key_of(i), result_of(i)));
  EXPECT_EQ(cache.size(), kBound);
  EXPECT_EQ(cache.evictions(), kDesigns - static_cast<long long>(kBound));
  for (int i = 0; i < kDesigns; ++i) {
    const CachedResult* hit = cache.find(key_of(i));
    if (i < kDesigns - static_cast<int>(kBound)) {
      ASSERT_EQ(hit, nullptr) << "design " << i << " should have been evicted";
    } else {
      ASSERT_NE(hit, nullptr) << "design " << i << " was lost";
      ASSERT_TRUE(same(*hit, result_of(i))) << "design " << i;
    }
  }
  // The first result of a design wins, also for the last one in.
  EXPECT_FALSE(cache.insert(key_of(kDesigns - 1), result_of(0)));
  EXPECT_TRUE(same(*cache.find(key_of(kDesigns - 1)), result_of(kDesigns - 1)));
}

TEST(ResultCacheLayout, KeysOfEveryLengthAndSignOfZeroAreDesignsOfTheirOwn) {
  ResultCache cache(100);
  const GeneKey design = key_of(7, 8);
  const GeneKey variant = key_of(7, 9);  // a robust variant: the design's genes and one more
  const GeneKey empty;
  ASSERT_EQ(variant.substr(0, design.size()), design);
  EXPECT_TRUE(cache.insert(design, result_of(1)));
  EXPECT_TRUE(cache.insert(variant, result_of(2)));
  EXPECT_TRUE(cache.insert(empty, result_of(3)));
  EXPECT_TRUE(cache.insert(gene_key({0.0}), result_of(4)));
  EXPECT_TRUE(cache.insert(gene_key({-0.0}), result_of(5)));
  EXPECT_EQ(cache.size(), 5u);
  EXPECT_TRUE(same(*cache.find(design), result_of(1)));
  EXPECT_TRUE(same(*cache.find(variant), result_of(2)));
  EXPECT_TRUE(same(*cache.find(empty), result_of(3)));
  EXPECT_TRUE(same(*cache.find(gene_key({0.0})), result_of(4)));
  EXPECT_TRUE(same(*cache.find(gene_key({-0.0})), result_of(5)));
  EXPECT_EQ(cache.find(key_of(7, 7)), nullptr);
}

TEST(ResultCacheLayout, StreamsOutAndBackInPiecesToTheSameEntriesInTheSameOrder) {
  ResultCache cache(15'000);  // about 1.5 MB in the checkpoint's form: more than one piece
  for (int i = 0; i < 40'000; ++i) cache.insert(key_of(i, 8 + i % 3), result_of(i));
  std::string whole;
  cache.write(whole);
  std::string pieces;
  int calls = 0;
  cache.write([&](std::string_view piece) {
    pieces += piece;
    ++calls;
  });
  EXPECT_EQ(pieces, whole);
  EXPECT_GT(calls, 1) << "the cache is handed out a block at a time, not built whole";

  ResultCache copy(15'000);
  std::size_t at = 0;
  copy.read([&](char* into, std::size_t bytes) {
    ASSERT_LE(at + bytes, whole.size());
    std::memcpy(into, whole.data() + at, bytes);
    at += bytes;
  });
  EXPECT_EQ(at, whole.size());
  EXPECT_EQ(copy.size(), cache.size());
  EXPECT_EQ(copy.evictions(), cache.evictions());
  std::string again;
  copy.write(again);
  EXPECT_EQ(again, whole) << "same entries, same order";
  // Both evict the same design next: the oldest kept, 40,000 - 15,000 = 25,000.
  copy.insert(key_of(-1), result_of(1));
  EXPECT_EQ(copy.find(key_of(25'000, 8 + 25'000 % 3)), nullptr);
  EXPECT_NE(copy.find(key_of(25'001, 8 + 25'001 % 3)), nullptr);
}

TEST(ResultCacheLayout, ADamagedKeyLengthIsRefusedBeforeAnythingIsAllocatedForIt) {
  ResultCache cache(10);
  cache.insert(key_of(1), result_of(1));
  std::string bytes;
  cache.write(bytes);
  const std::uint32_t huge = 0xfffffff0U;
  std::memcpy(bytes.data() + 16, &huge, sizeof huge);  // the first entry's key length
  ResultCache copy(10);
  std::string_view in(bytes);
  try {
    copy.read(in);
    FAIL() << "a key of 4 GB was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("a key of 4294967280 bytes"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace gripfarm
