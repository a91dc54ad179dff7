#!/usr/bin/env bash
# Builds GripFarm and runs the whole test suite (the README's second command; CI calls it too).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
cd build
ctest --output-on-failure -j"$(nproc)" "$@"
