// The coordinator's heap reserved up front (cli/heap_reserve.hpp): allocations up to the
// reserved size then take no page fault; larger ones still do, one per page. And the thresholds
// every gripfarm process starts with: a freed block up to 1 MiB stays on the heap for reuse.

#include <sys/resource.h>

#include <cstdlib>
#include <cstring>

#include <gtest/gtest.h>

#include "cli/heap_reserve.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define GRIPFARM_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define GRIPFARM_TEST_ASAN 1
#endif
#endif

namespace gripfarm::cli {
namespace {

#ifdef GRIPFARM_TEST_ASAN
// AddressSanitizer's allocator replaces glibc's: its pages are not kept by mallopt's thresholds.
constexpr bool kGlibcMalloc = false;
#else
constexpr bool kGlibcMalloc = true;
#endif

constexpr std::size_t kMiB = std::size_t{1} << 20;
constexpr std::size_t kPage = 4096;

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

/// Minor page faults taken by allocating `bytes` and writing every page of it.
long faults_to_fill(std::size_t bytes) {
  const long before = minor_faults();
  auto* block = static_cast<char*>(std::malloc(bytes));
  if (block == nullptr) return -1;
  std::memset(block, 1, bytes);
  asm volatile("" : : "r"(block) : "memory");  // the writes happen: not optimised away
  const long after = minor_faults();
  std::free(block);
  return after - before;
}

TEST(HeapReserve, AllocationsUpToTheReservedSizeThenTakeNoPageFault) {
  if (!kGlibcMalloc) GTEST_SKIP() << "glibc's malloc only (built with AddressSanitizer)";
  ASSERT_TRUE(reserve_heap(8 * kMiB));
  // 1,536 pages: without the reservation each would fault (an mmap of its own, or new heap).
  EXPECT_LT(faults_to_fill(6 * kMiB), 32);
  // Freed and taken again: still populated, the heap was not trimmed.
  EXPECT_LT(faults_to_fill(7 * kMiB), 32);
}

TEST(HeapReserve, ABlockLargerThanTheReservationStillFaultsOncePerPage) {
  if (!kGlibcMalloc) GTEST_SKIP() << "glibc's malloc only (built with AddressSanitizer)";
  ASSERT_TRUE(reserve_heap(4 * kMiB));
  // 12 MiB is above the 4 MiB threshold just set: mmapped on its own, every page faults.
  EXPECT_GE(faults_to_fill(12 * kMiB), static_cast<long>(12 * kMiB / kPage) * 9 / 10);
}

TEST(HeapThresholds, AFreedBlockUpTo1MiBIsTakenAgainWithoutAPageFaultALargerOneFaultsAgain) {
  if (!kGlibcMalloc) GTEST_SKIP() << "glibc's malloc only (built with AddressSanitizer)";
  keep_freed_heap_for_reuse();
  constexpr std::size_t kBelow = 900 * 1024;  // 225 pages, under the 1 MiB threshold
  constexpr std::size_t kAbove = 1536 * 1024;  // 384 pages, over it
  ASSERT_GT(faults_to_fill(kBelow), 0);  // new heap the first time
  // Taken again from the heap, which kept it: glibc's defaults (128 KiB) would have mmapped the
  // first block on its own and the second would fault in fresh heap pages.
  EXPECT_LT(faults_to_fill(kBelow), 8);
  // Over the threshold: an mmap of its own each time, every page faulting again.
  ASSERT_GT(faults_to_fill(kAbove), 0);
  EXPECT_GE(faults_to_fill(kAbove), static_cast<long>(kAbove / kPage) * 9 / 10);
}

TEST(HeapReserve, RefusesSizesMallocCannotKeepOnTheHeap) {
  EXPECT_FALSE(reserve_heap(0));
  EXPECT_FALSE(reserve_heap(kPage));
  EXPECT_FALSE(reserve_heap(32 * kMiB));  // glibc's ceiling for M_MMAP_THRESHOLD
}

}  // namespace
}  // namespace gripfarm::cli
