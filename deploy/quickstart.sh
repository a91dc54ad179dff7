#!/usr/bin/env bash
# The README's first command: installs the dependencies (apt-get), builds the gripfarm executable
# (only it: the tests and benchmarks are built by deploy/test.sh and deploy/build.sh), and runs
# the main job on the bundled cylinder scenario. Extra arguments are passed to that job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh --target gripfarm
if ./build/cli/gripfarm --help 2>&1 | grep -qE '^ +run( |$)'; then
  run_dir=runs/cylinder-$(date +%Y%m%d-%H%M%S)
  echo "gripfarm: optimising scenarios/cylinder.json with $(nproc) local workers into $run_dir" >&2
  exec ./build/cli/gripfarm run --scenario scenarios/cylinder.json --workers "$(nproc)" --run-dir "$run_dir" "$@"
fi
exec ./build/cli/gripfarm eval --scenario scenarios/cylinder.json "$@"
