#!/usr/bin/env bash
# Usage: [GPUS=8 GPUS_PER_NODE=8 CPUS_PER_TASK=5 SRUN_ARGS=...] tools/slurm_train.sh PARTITION JOB_NAME CONFIG WORK_DIR [train.py arguments...]
#
# Preemption: tools/train.py exits with status 75 after SIGTERM (it saves a checkpoint at the next iteration
# first). Inside an sbatch job (SLURM_JOB_ID set) the job is then requeued with `scontrol requeue` and, when
# slurm starts it again (SLURM_RESTART_COUNT > 0), training continues with --resume. Run from a login node
# (no job), srun is started again with --resume, at most MAX_REQUEUES times (default 10). REQUEUE=0 turns
# both off. Any other exit status is passed on unchanged.
set -euo pipefail
PARTITION=$1
JOB_NAME=$2
CONFIG=$3
WORK_DIR=$4
GPUS=${GPUS:-8}
GPUS_PER_NODE=${GPUS_PER_NODE:-8}
CPUS_PER_TASK=${CPUS_PER_TASK:-5}
SRUN_ARGS=${SRUN_ARGS:-}
REQUEUE=${REQUEUE:-1}
MAX_REQUEUES=${MAX_REQUEUES:-10}
PREEMPTED=75
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
PYTHON=${PYTHON:-$([[ -x "$ROOT/.venv/bin/python" ]] && echo "$ROOT/.venv/bin/python" || echo python)}

RESUME=()
if [[ "${SLURM_RESTART_COUNT:-0}" -gt 0 ]]; then
    RESUME=(--resume)  # a requeued job continues from the newest readable checkpoint of WORK_DIR
fi

run_training() {
    # srun in the background so that a SIGTERM to this script reaches training (which then checkpoints).
    PYTHONPATH="$ROOT:${PYTHONPATH:-}" srun -p "$PARTITION" --job-name="$JOB_NAME" \
        --gres=gpu:"$GPUS_PER_NODE" --ntasks="$GPUS" --ntasks-per-node="$GPUS_PER_NODE" \
        --cpus-per-task="$CPUS_PER_TASK" --kill-on-bad-exit=1 $SRUN_ARGS \
        "$PYTHON" -u "$ROOT/tools/train.py" "$CONFIG" --work-dir="$WORK_DIR" --launcher=slurm "$@" &
    local pid=$!
    trap 'kill -TERM "$pid" 2>/dev/null || true' TERM
    local status=0
    wait "$pid" || status=$?
    while kill -0 "$pid" 2>/dev/null; do  # wait returned early for the trapped signal
        status=0
        wait "$pid" || status=$?
    done
    trap - TERM
    return "$status"
}

attempt=0
while true; do
    status=0
    run_training "${@:5}" ${RESUME[@]+"${RESUME[@]}"} || status=$?
    if [[ "$status" -ne "$PREEMPTED" || "$REQUEUE" == 0 ]]; then
        exit "$status"
    fi
    if [[ -n "${SLURM_JOB_ID:-}" ]]; then
        if scontrol requeue "$SLURM_JOB_ID"; then
            echo "slurm_train.sh: preempted; job $SLURM_JOB_ID requeued, it resumes from $WORK_DIR" >&2
            exit 0
        fi
        echo "slurm_train.sh: preempted; scontrol requeue $SLURM_JOB_ID refused (job not requeueable?)," \
             "resuming in this allocation" >&2
    fi
    attempt=$((attempt + 1))
    if [[ "$attempt" -gt "$MAX_REQUEUES" ]]; then
        echo "slurm_train.sh: preempted $attempt times, more than MAX_REQUEUES=$MAX_REQUEUES; giving up" >&2
        exit "$status"
    fi
    echo "slurm_train.sh: preempted (exit status $PREEMPTED); starting again with --resume" \
         "($attempt of at most $MAX_REQUEUES)" >&2
    RESUME=(--resume)
done
