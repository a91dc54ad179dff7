#!/usr/bin/env bash
# GripFarm on a Slurm allocation: the coordinator on the first node, one worker per node with
# one slot per allocated CPU. Submit with e.g.
#   sbatch --nodes=4 --cpus-per-task=32 deploy/slurm/gripfarm.sbatch scenarios/cylinder.json runs/cyl-1
# Re-submitting with the same run dir resumes the run (nothing already evaluated is redone).
#SBATCH --job-name=gripfarm
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=32
#SBATCH --time=12:00:00
set -euo pipefail

SCENARIO=${1:?usage: sbatch gripfarm.sbatch SCENARIO.json RUN_DIR}
RUN_DIR=${2:?usage: sbatch gripfarm.sbatch SCENARIO.json RUN_DIR}
PORT=${GRIPFARM_PORT:-5555}
GRIPFARM=${GRIPFARM:-gripfarm}

HEAD=$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)
RESUME=()
if [[ -s "$RUN_DIR/journal.jsonl" ]]; then RESUME=(--resume); fi

# Coordinator on the first node (it uses almost no CPU; a worker shares that node).
srun --nodes=1 --ntasks=1 --nodelist="$HEAD" --cpus-per-task=1 --overlap \
  "$GRIPFARM" coordinator --scenario "$SCENARIO" --bind "tcp://*:$PORT" --run-dir "$RUN_DIR" "${RESUME[@]}" &
COORDINATOR=$!

# One worker per node; they retry until the coordinator listens and reconnect if it restarts.
srun --nodes="$SLURM_JOB_NUM_NODES" --ntasks-per-node=1 --overlap \
  "$GRIPFARM" worker --connect "tcp://$HEAD:$PORT" --slots "$SLURM_CPUS_PER_TASK" &
WORKERS=$!

# The run ends with the coordinator; then the workers are stopped (SIGTERM: bye and exit).
set +e
wait "$COORDINATOR"
STATUS=$?
kill -TERM "$WORKERS" 2>/dev/null
wait "$WORKERS" 2>/dev/null
exit "$STATUS"
