#!/usr/bin/env bash
# gripfarm beside DEAP's multiprocessing pool on the same workload: 8-D Rastrigin, population 200,
# 100 generations, 2 worker processes, whole process each (start-up and shutdown included),
# median of RUNS runs each, interleaved so both see the same load. With --busy-disk a
# background `dd oflag=dsync` keeps the run directory's disk busy (a shared lab disk), which
# is what the journal's fdatasync waits on. Prints the medians and their ratio per --sync.
#
# Usage: bench/deap_comparison.sh [--busy-disk] [--runs N] [--sync "generation checkpoint none"]
#        (GRIPFARM=path/to/gripfarm, default build/cli/gripfarm; --sync default passes no --sync,
#        for a gripfarm from before it)
# DEAP is the Debian package python3-deap; without it the script says so and exits 0.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
gripfarm="${GRIPFARM:-$here/../build/cli/gripfarm}"
runs=3 busy=0 policies="generation checkpoint none"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --busy-disk) busy=1 ;;
    --runs) runs="$2"; shift ;;
    --sync) policies="$2"; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
  shift
done
if ! /usr/bin/python3 -c 'import deap' 2>/dev/null; then
  echo "deap_comparison: DEAP is not installed (apt-get install python3-deap); skipped"
  exit 0
fi
work="$(mktemp -d "${TMPDIR:-/tmp}/gripfarm-deap-XXXXXX")"
dd_pid=""
cleanup() {
  if [[ -n "$dd_pid" ]]; then kill "$dd_pid" 2>/dev/null || true; wait "$dd_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
cat > "$work/rastrigin.json" <<'EOF'
{"name": "rastrigin-8", "objective": "rastrigin", "dimension": 8, "seed": 1, "timeout_s": 10,
 "ga": {"population_size": 200, "generations": 100, "fitness_limit": -1e300, "stall_generations": 1000000}}
EOF
if [[ $busy == 1 ]]; then
  # Small synchronous writes on the same file system as the run directories, for ever.
  ( while true; do dd if=/dev/zero of="$work/busy.bin" bs=64k count=256 oflag=dsync status=none; done ) &
  dd_pid=$!
fi
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

echo "Rastrigin-8, population 200, 100 generations, 2 workers; disk: $([[ $busy == 1 ]] && echo 'busy (background dd oflag=dsync)' || echo quiet); $runs runs each, medians"
# Each run: wall seconds and CPU seconds (user + system of the process and the children it
# waited for: DEAP's pool processes, gripfarm's local workers), from /usr/bin/time; the wall time
# from the shell's microsecond clock around it, since /usr/bin/time's %e has 10 ms steps (a
# gripfarm run takes ~0.14 s).
timed() {
  local t0=$EPOCHREALTIME
  /usr/bin/time -f "%e %U %S" -o "$work/time.txt" "$@" > "$work/out.txt" 2> "$work/err.txt"
  local t1=$EPOCHREALTIME
  awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f\n", b - a }' > "$work/wall.txt"
}
wall() { cat "$work/wall.txt"; }
cpu() { awk '{printf "%.3f", $2 + $3}' "$work/time.txt"; }
declare -A gf_wall gf_cpu
deap_wall=() deap_cpu=()
for ((i = 1; i <= runs; i++)); do
  timed /usr/bin/python3 "$here/deap_rastrigin.py" --workers 2
  deap_wall+=("$(wall)") deap_cpu+=("$(cpu)")
  echo "  run $i: $(cat "$work/out.txt") (cpu $(cpu) s)"
  for policy in $policies; do
    sync=(--sync "$policy")
    [[ $policy == default ]] && sync=()  # an older gripfarm without --sync
    timed "$gripfarm" run --scenario "$work/rastrigin.json" --workers 2 \
      --run-dir "$work/run-$policy-$i" --quiet "${sync[@]}"
    evals="$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['evaluations'])" "$work/run-$policy-$i/result.json")"
    gf_wall[$policy]+="$(wall) " gf_cpu[$policy]+="$(cpu) "
    echo "  run $i: gripfarm --sync $policy: $evals evaluations in $(wall) s whole process (cpu $(cpu) s)"
    rm -rf "$work/run-$policy-$i"
  done
done
dw="$(printf '%s\n' "${deap_wall[@]}" | median)" dc="$(printf '%s\n' "${deap_cpu[@]}" | median)"
echo "median: deap ${dw} s wall, ${dc} s cpu"
for policy in $policies; do
  w="$(tr ' ' '\n' <<< "${gf_wall[$policy]}" | grep . | median)"
  c="$(tr ' ' '\n' <<< "${gf_cpu[$policy]}" | grep . | median)"
  echo "median: gripfarm --sync $policy ${w} s wall, ${c} s cpu: $(python3 -c "print(f'{$dw / $w:.2f}x DEAP by wall time, {$dc / $c:.2f}x by CPU')")"
done
