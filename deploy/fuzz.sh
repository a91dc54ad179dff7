#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz/, clang-14, ASan + UBSan, into build-fuzz/) and runs
# each one, starting from its committed corpus tests/fuzz/corpus/<harness>/; docs/testing.md.
#   deploy/fuzz.sh                   short run for CI: 15 s per harness
#   deploy/fuzz.sh --long [HARNESS]  FUZZ_SECONDS (default 1800) per harness
# Fails on the first crash, oracle failure, leak or slow input; the input is saved as
# build-fuzz/artifacts/<harness>-crash-* (or -timeout-*, -leak-*). New inputs found go to
# build-fuzz/corpus/<harness>/, never into the committed corpus. FUZZ_SEED fixes libFuzzer's seed.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=15
if [[ ${1:-} == --long ]]; then
  seconds=${FUZZ_SECONDS:-1800}
  shift
fi
harnesses=("$@")
((${#harnesses[@]})) || harnesses=(protocol scenario journal)
declare -A max_len=([protocol]=8192 [scenario]=4096 [journal]=16384)

bash deploy/setup.sh clang-14 libclang-rt-14-dev
build=build-fuzz
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" \
  -DCMAKE_CXX_COMPILER=clang++-14 -DGRIPFARM_FUZZ=ON -DGRIPFARM_BUILD_BENCH=OFF >/dev/null
cmake --build "$build" -j"$(nproc)" --target "${harnesses[@]/%/_fuzz}"

mkdir -p "$build/artifacts" "$build/logs"
for h in "${harnesses[@]}"; do
  [[ -n ${max_len[$h]:-} ]] || { echo "fuzz: unknown harness $h (protocol, scenario, journal)" >&2; exit 2; }
  work="$build/corpus/$h"
  mkdir -p "$work"
  args=(-max_total_time="$seconds" -max_len="${max_len[$h]}" -timeout=10 -rss_limit_mb=2048
        -print_final_stats=1 -artifact_prefix="$build/artifacts/$h-")
  [[ -f tests/fuzz/$h.dict ]] && args+=(-dict="tests/fuzz/$h.dict")
  [[ -n ${FUZZ_SEED:-} ]] && args+=(-seed="$FUZZ_SEED")
  log="$build/logs/$h.log"
  echo "fuzz: $h for ${seconds} s (log $log)"
  if ! "$build/tests/fuzz/${h}_fuzz" "${args[@]}" "$work" "tests/fuzz/corpus/$h" >"$log" 2>&1; then
    tail -n 60 "$log" >&2
    echo "fuzz: $h FAILED; the input is in $build/artifacts/ (docs/testing.md: add it to the corpus)" >&2
    exit 1
  fi
  grep -E '^Done ' "$log" | sed "s/^/fuzz: $h: /"
done
echo "fuzz: ${#harnesses[@]} harness(es) ran ${seconds} s each without a crash"
