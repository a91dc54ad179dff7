#include "cli/heap_reserve.hpp"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>

#ifndef MADV_POPULATE_WRITE
#define MADV_POPULATE_WRITE 23  // Linux 5.14; older headers lack the name
#endif

namespace gripfarm::cli {

namespace {

/// glibc's upper bound for M_MMAP_THRESHOLD on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX).
constexpr std::size_t kMaxMmapThreshold = std::size_t{32} << 20;

}  // namespace

bool reserve_heap(std::size_t bytes) {
  const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  if (bytes < 2 * page || bytes + page > kMaxMmapThreshold) return false;
  // Without these, malloc(bytes) would be an mmap of its own and free() would hand it back.
  if (::mallopt(M_MMAP_THRESHOLD, static_cast<int>(bytes + page)) != 1 ||
      ::mallopt(M_TRIM_THRESHOLD, static_cast<int>(2 * bytes + page)) != 1)
    return false;
  void* block = std::malloc(bytes);
  if (block == nullptr) return false;
  const auto start = reinterpret_cast<std::uintptr_t>(block);
  const std::uintptr_t first = (start + page - 1) & ~(page - 1);
  const std::uintptr_t end = (start + bytes) & ~(page - 1);
  const bool populated =
      ::madvise(reinterpret_cast<void*>(first), end - first, MADV_POPULATE_WRITE) == 0;
  std::free(block);
  return populated;
}

void keep_freed_heap_for_reuse() {
  constexpr int kMmapThreshold = 1 << 20;
  ::mallopt(M_MMAP_THRESHOLD, kMmapThreshold);
  ::mallopt(M_TRIM_THRESHOLD, 2 * kMmapThreshold);
}

}  // namespace gripfarm::cli
