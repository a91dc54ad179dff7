#!/usr/bin/env bash
# GripFarm on a SLURM allocation: the coordinator in the batch step (first node), one worker per
# node with one slot per CPU the job has there. Submit from anywhere:
#   sbatch [sbatch options] deploy/slurm/gripfarm.sbatch SCENARIO.json RUN_DIR [options]
# e.g. sbatch --nodes=4 --exclusive deploy/slurm/gripfarm.sbatch scenarios/cylinder.json runs/cyl-1 --seed 7
# Without sbatch options the partition's defaults apply (often one CPU on one node).
# Options after RUN_DIR: --seed S, --set key=value (repeatable) and any other `gripfarm
# coordinator` option go to the coordinator; --slots K sets the slots per worker (default: the
# CPUs the job has on that node). Environment: GRIPFARM (the binary; default: next to this script,
# i.e. ../../build/cli/gripfarm in a source tree or ../../../bin/gripfarm when installed, else
# gripfarm on PATH), GRIPFARM_BIND (default tcp://127.0.0.1:* on one node, tcp://*:* on several:
# the kernel picks a free port, so jobs sharing a node never clash), GRIPFARM_COORDINATOR_ARGS and
# GRIPFARM_WORKER_ARGS (extra options; split on spaces), GRIPFARM_KEYS (a directory on the shared
# filesystem, mode 0700: the coordinator's and each node's CURVE keys, coordinator.key and
# NODENAME.key, made there with `gripfarm keygen` when missing; each node's worker uses its own,
# the coordinator admits the allocation's nodes' keys).
# Re-submitting with the same RUN_DIR resumes the run; a finished one is left as it is ("already
# finished", exit 0). deploy/README.md walks through it; tests/deploy/slurm_test.sh runs it.
#SBATCH --job-name=gripfarm
set -euo pipefail

usage() {
  echo "usage: sbatch gripfarm.sbatch SCENARIO.json RUN_DIR [--seed S] [--set key=value ...] [--slots K] [coordinator options]" >&2
  exit 2
}
(($# >= 2)) || usage
SCENARIO=$1
RUN_DIR=$2
shift 2
COORDINATOR_ARGS=()
SLOTS=
while (($# > 0)); do
  case $1 in
    --seed) (($# >= 2)) || usage; COORDINATOR_ARGS+=(--set "seed=$2"); shift 2 ;;
    --seed=*) COORDINATOR_ARGS+=(--set "seed=${1#--seed=}"); shift ;;
    --slots) (($# >= 2)) || usage; SLOTS=$2; shift 2 ;;
    --slots=*) SLOTS=${1#--slots=}; shift ;;
    --workers|--workers=*|--resume|--resume=*|--run-dir|--run-dir=*|--scenario|--scenario=*|--endpoint-file|--endpoint-file=*)
      echo "gripfarm.sbatch: $1: set by this script (one worker per node; resume by re-submitting the run dir)" >&2
      exit 2 ;;
    *) COORDINATOR_ARGS+=("$1"); shift ;;
  esac
done
if [[ -z ${SLURM_JOB_ID:-} ]]; then
  echo "gripfarm.sbatch: not inside a SLURM job; submit it with sbatch" >&2
  exit 2
fi

# sbatch runs a copy of this file from its spool directory: the submitted path is in the job's
# Command (relative to its WorkDir).
script_dir() {
  local job command workdir
  job=$(scontrol show job "$SLURM_JOB_ID" 2>/dev/null || true)
  command=$(sed -n 's/^ *Command=\([^ ]*\).*/\1/p' <<<"$job" | head -n 1)
  workdir=$(sed -n 's/^ *WorkDir=\(.*\)$/\1/p' <<<"$job" | head -n 1)
  if [[ -n $command && $command != /* ]]; then command=${workdir:-$PWD}/$command; fi
  [[ -n $command && -f $command ]] || command=$0
  (cd "$(dirname "$command")" && pwd)
}
if [[ -z ${GRIPFARM:-} ]]; then
  dir=$(script_dir)
  for candidate in "$dir/../../build/cli/gripfarm" "$dir/../../../bin/gripfarm"; do
    if [[ -x $candidate ]]; then GRIPFARM=$candidate; break; fi
  done
  GRIPFARM=${GRIPFARM:-$(command -v gripfarm || true)}
fi
if [[ -z $GRIPFARM || ! -x $GRIPFARM ]]; then
  echo "gripfarm.sbatch: cannot find the gripfarm binary (set GRIPFARM=/path/to/gripfarm)" >&2
  exit 2
fi

mapfile -t NODE_NAMES < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
HEAD=${NODE_NAMES[0]}
NODES=${SLURM_JOB_NUM_NODES:-1}
# Workers on other nodes reach the coordinator where slurmctld reaches its node (NodeAddr, which
# is the node name unless slurm.conf sets another).
HEAD_ADDR=$(scontrol show node "$HEAD" 2>/dev/null | sed -n 's/.*NodeAddr=\([^ ]*\).*/\1/p' | head -n 1)
HEAD_ADDR=${HEAD_ADDR:-$HEAD}
if ((NODES == 1)); then BIND=${GRIPFARM_BIND:-tcp://127.0.0.1:*}; else BIND=${GRIPFARM_BIND:-tcp://*:*}; fi
RESUME=()
if [[ -s $RUN_DIR/journal.jsonl ]]; then RESUME=(--resume); fi
WORK=$(mktemp -d "${TMPDIR:-/tmp}/gripfarm-$SLURM_JOB_ID.XXXXXX")
COORDINATOR=
WORKERS=
# shellcheck disable=SC2317  # called by the EXIT trap
cleanup() { rm -rf "$WORK"; }
trap cleanup EXIT
# scancel / the time limit: SLURM sends SIGTERM to every process of the job; the coordinator then
# stops resumable (checkpoint) and the workers say bye. The script only waits for them.
trap 'if [[ -n $COORDINATOR ]]; then kill -TERM "$COORDINATOR" 2>/dev/null || true; fi' TERM INT

# A key per node: a worker's identity includes its key, and --verify-share waits for an answer
# from a worker with another one, so nodes sharing one key count as one worker.
KEY_COORDINATOR_ARGS=()
if [[ -n ${GRIPFARM_KEYS:-} ]]; then
  [[ -d $GRIPFARM_KEYS ]] || mkdir -m 0700 "$GRIPFARM_KEYS"
  GRIPFARM_KEYS=$(cd "$GRIPFARM_KEYS" && pwd)
  for name in coordinator "${NODE_NAMES[@]}"; do
    if [[ ! -e $GRIPFARM_KEYS/$name.key ]]; then
      # Two jobs making the same key at once: keygen refuses to overwrite, one of them wins.
      "$GRIPFARM" keygen "$name" --out "$GRIPFARM_KEYS" >/dev/null 2>"$WORK/keygen.err" ||
        [[ -e $GRIPFARM_KEYS/$name.pub ]] || { cat "$WORK/keygen.err" >&2; exit 2; }
      echo "gripfarm.sbatch: made the key $GRIPFARM_KEYS/$name.key"
    fi
  done
  for name in "${NODE_NAMES[@]}"; do
    [[ -s $GRIPFARM_KEYS/$name.pub ]] || { echo "gripfarm.sbatch: $GRIPFARM_KEYS/$name.pub missing" >&2; exit 2; }
    cat "$GRIPFARM_KEYS/$name.pub"
  done >"$WORK/workers.allow"
  KEY_COORDINATOR_ARGS=(--key "$GRIPFARM_KEYS/coordinator.key" --allow "$WORK/workers.allow")
elif ((NODES > 1)) && [[ " ${GRIPFARM_WORKER_ARGS:-} " == *" --key "* ]]; then
  echo "gripfarm.sbatch: GRIPFARM_WORKER_ARGS gives every node the same --key: they count as one" \
    "worker for --verify-share; GRIPFARM_KEYS=DIR gives each node its own (deploy/README.md)" >&2
fi

# shellcheck disable=SC2086  # the extra options are split on purpose
"$GRIPFARM" coordinator --scenario "$SCENARIO" --run-dir "$RUN_DIR" "${RESUME[@]}" --bind "$BIND" \
  --endpoint-file "$WORK/endpoint" "${KEY_COORDINATOR_ARGS[@]}" "${COORDINATOR_ARGS[@]}" \
  ${GRIPFARM_COORDINATOR_ARGS:-} &
COORDINATOR=$!

# Returns the coordinator's exit status once it ended (a wait interrupted by a signal is resumed).
wait_coordinator() {
  local status
  while true; do
    set +e
    wait "$COORDINATOR"
    status=$?
    set -e
    if ! kill -0 "$COORDINATOR" 2>/dev/null; then return "$status"; fi
  done
}

# The coordinator writes the endpoint it bound once it listens; it ends at once, without
# writing it, for a finished run or bad input.
while [[ ! -s $WORK/endpoint ]]; do
  if ! kill -0 "$COORDINATOR" 2>/dev/null; then
    status=0
    wait_coordinator || status=$?
    exit "$status"
  fi
  sleep 0.1
done
ENDPOINT=$(<"$WORK/endpoint")
ENDPOINT=${ENDPOINT/\/\/0.0.0.0:/\/\/$HEAD_ADDR:}
ENDPOINT=${ENDPOINT/\/\/\[::\]:/\/\/$HEAD_ADDR:}

# One worker per node with every CPU the job has there (--whole); they retry until the
# coordinator answers and reconnect if it restarts. A gripfarm whose worker can exit when told
# the run is finished is asked to (the step then ends by itself).
WORKER_EXIT=()
if "$GRIPFARM" worker --help 2>/dev/null | grep -q -- --exit-when-finished; then
  WORKER_EXIT=(--exit-when-finished)
fi
# Each task picks its node's key ($3: the key directory, empty without GRIPFARM_KEYS).
# shellcheck disable=SC2016,SC2086
srun --overlap --whole --nodes="$NODES" --ntasks-per-node=1 --kill-on-bad-exit=0 \
  --job-name=gripfarm-workers \
  bash -c 'keys=(); if [[ -n $3 ]]; then keys=(--key "$3/$SLURMD_NODENAME.key" --server-key "$3/coordinator.pub"); fi
    exec "$0" worker --connect "$1" --slots "${2:-$SLURM_CPUS_ON_NODE}" "${keys[@]}" "${@:4}"' \
  "$GRIPFARM" "$ENDPOINT" "$SLOTS" "${GRIPFARM_KEYS:-}" "${WORKER_EXIT[@]}" ${GRIPFARM_WORKER_ARGS:-} &
WORKERS=$!

STATUS=0
wait_coordinator || STATUS=$?

# The run is over: stop the workers with SIGINT, which gripfarm worker treats like SIGTERM (bye,
# evaluation processes stopped, exit 0). Not SIGTERM: slurmstepd marks a step that is sent SIGTERM
# as CANCELLED and logs an error, and signalling srun itself makes it kill the step (SIGKILL).
worker_step() {
  squeue --steps --jobs="$SLURM_JOB_ID" --noheader --format="%i %j" 2>/dev/null |
    awk '$2 == "gripfarm-workers" { print $1; exit }'
}
STEP=$(worker_step)
for ((i = 0; i < 100 && ${#STEP} == 0; ++i)); do  # a step that is still starting: up to 10 s
  kill -0 "$WORKERS" 2>/dev/null || break
  sleep 0.1
  STEP=$(worker_step)
done
if [[ -n $STEP ]]; then
  scancel --signal=INT "$STEP" 2>/dev/null || true
else
  kill -TERM "$WORKERS" 2>/dev/null || true
fi
wait "$WORKERS" 2>/dev/null || true
exit "$STATUS"
