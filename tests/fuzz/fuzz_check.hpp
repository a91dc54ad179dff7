#pragma once
// What the fuzz harnesses share: the libFuzzer entry point's signature and a check that stops
// the run (libFuzzer saves the input as crash-*) when an oracle does not hold.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace gripfarm::fuzz {

/// Aborts with `what` on stderr when `ok` is false.
inline void check(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz oracle failed: %s\n", what);
  std::abort();
}

}  // namespace gripfarm::fuzz
