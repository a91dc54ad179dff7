#!/usr/bin/env bash
# Builds GripFarm and its whole test suite with AddressSanitizer + UndefinedBehaviorSanitizer
# (clang-14, build-asan/) and runs ctest; docs/testing.md. Extra arguments go to ctest.
# Every process the tests start (the gripfarm binaries, forked simulations) is the sanitized
# build and writes any report to build-asan/sanitizer-logs/; a report there fails the run even
# when the process that wrote it was a child whose exit the test did not see.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh clang-14 libclang-rt-14-dev
build=build-asan
# -O1 (as the sanitizers' documentation recommends) with assertions on.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" \
  -DCMAKE_CXX_COMPILER=clang++-14 -DGRIPFARM_SANITIZE=ON -DGRIPFARM_BUILD_BENCH=OFF >/dev/null
cmake --build "$build" -j"$(nproc)"
logs="$PWD/$build/sanitizer-logs"
rm -rf "$logs"
mkdir -p "$logs"
export ASAN_OPTIONS="log_path=$logs/asan:detect_leaks=1:check_initialization_order=1"
export UBSAN_OPTIONS="log_path=$logs/ubsan:print_stacktrace=1"
status=0
(cd "$build" && ctest --output-on-failure -j"$(nproc)" "$@") || status=$?
if compgen -G "$logs/*" >/dev/null; then
  echo "test-sanitizers: sanitizer reports in $logs:" >&2
  for f in "$logs"/*; do
    echo "==== $f" >&2
    cat "$f" >&2
  done
  status=1
fi
exit "$status"
