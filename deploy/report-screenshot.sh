#!/usr/bin/env bash
# Makes docs/report-cylinder.png, the README's picture of a report: the default optimisation of
# scenarios/cylinder.json (seed 1, two local workers), `gripfarm report`, then a screenshot of the
# top of report.html in headless Chromium (Debian's chromium, installed by deploy/setup.sh).
# Usage: deploy/report-screenshot.sh [BUILD_DIR (default build)] [OUTPUT (default docs/report-cylinder.png)]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-docs/report-cylinder.png}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/cli/gripfarm" run --scenario scenarios/cylinder.json --workers 2 --quiet --run-dir "$work/run"
"$build/cli/gripfarm" report "$work/run"
chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --user-data-dir="$work/profile" --hide-scrollbars --window-size=1000,1700 \
  --screenshot="$out" "file://$work/run/report.html" 2>/dev/null
echo "$out: $(stat -c %s "$out") bytes"
