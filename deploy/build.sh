#!/usr/bin/env bash
# Configures and builds GripFarm into ./build (Release):
#   deploy/build.sh [--target NAME]... [CMAKE_ARGS...]
# Without --target it builds the default targets: the gripfarm executable and the test suite.
# --target gripfarm builds the executable alone (deploy/quickstart.sh). The other arguments go to
# cmake's configure step, e.g. -DGRIPFARM_BUILD_BENCH=ON adds the benchmarks (build/bench/); like
# every cache option it stays on in build/ until -DGRIPFARM_BUILD_BENCH=OFF.
set -euo pipefail
cd "$(dirname "$0")/.."
targets=()
configure=()
while (($# > 0)); do
  case $1 in
    --target)
      (($# >= 2)) || { echo "deploy/build.sh: --target needs a target name" >&2; exit 2; }
      targets+=(--target "$2")
      shift 2
      ;;
    *) configure+=("$1"); shift ;;
  esac
done
bash deploy/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "${configure[@]}" >/dev/null
cmake --build build -j"$(nproc)" "${targets[@]}"
