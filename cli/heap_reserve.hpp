#pragma once
// The heap a `gripfarm run` coordinator is about to need, faulted in with one call. On the VMs
// the farm is measured on, each first touch of a page costs ~10 us (a fault into the
// hypervisor) while populating a range costs ~0.6 us per page; a short run's coordinator takes
// ~2,700 such faults (its cache, journal buffer, checkpoint text), ~25 ms of a ~160 ms run
// (docs/farm.md, "Start-up and shutdown").

#include <cstddef>

namespace gripfarm::cli {

/// Grows the heap by `bytes`, populates those pages at once (madvise MADV_POPULATE_WRITE) and
/// frees them again for malloc to reuse. To keep them there it sets glibc's thresholds as its
/// own dynamic rule would after freeing such a block: allocations up to `bytes` come from the
/// heap (M_MMAP_THRESHOLD) and the heap keeps up to twice `bytes` free (M_TRIM_THRESHOLD).
/// False, with nothing populated, when the kernel cannot populate (Linux before 5.14) or `bytes`
/// is below two pages or above glibc's 32 MiB threshold limit.
bool reserve_heap(std::size_t bytes);

/// Fixes glibc's thresholds where its dynamic rule would put them once a 1 MiB block had been
/// freed: blocks up to 1 MiB come from the heap and the heap keeps up to 2 MiB free. With the
/// defaults (128 KiB each) a process that allocates and frees message-sized buffers in a loop
/// (a worker, its evaluation child) hands the top of its heap back after each and faults it in
/// again: +35 ms of system time in a 0.13 s Rastrigin run (docs/farm.md). Called first thing in
/// every gripfarm process; reserve_heap raises both for the coordinator of `gripfarm run`.
void keep_freed_heap_for_reuse();

}  // namespace gripfarm::cli
