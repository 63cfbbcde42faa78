#!/bin/bash
# gonio workers as a Slurm job array, one worker per array task, against a running coordinator:
#   GONIO_COORDINATOR=coord.example.org:50051 sbatch --array=0-31 --cpus-per-task=8 \
#       deploy/slurm/gonio-workers.sbatch
# Each worker traces with SLURM_CPUS_PER_TASK threads and is named after the job and the array
# task (slurm-JOB-TASK, as `gonio workers` shows it). A worker exits 0, giving its node back, once
# the coordinator has had no task for it for GONIO_EXIT_WHEN_IDLE seconds (default 120); before
# that, the job's time limit or `scancel` sends SIGTERM, and the worker hands its task back
# (re-queued at once, the attempt not counted) and exits 0; --signal below gives that warning
# before the time limit, and --requeue puts a preempted or failed node's task back in Slurm's
# queue. With TLS and tokens (README "TLS and tokens"): GONIO_TLS_CA names the CA file, and the
# worker token comes from GONIO_TOKEN_FILE (or $GONIO_TOKEN).
# GONIO_WORKER names the binary when it is not on PATH.
#SBATCH --job-name=gonio-workers
#SBATCH --array=0-1
#SBATCH --cpus-per-task=1
#SBATCH --signal=B:TERM@60
#SBATCH --time=08:00:00
#SBATCH --requeue
#SBATCH --output=gonio-worker-%A_%a.log
set -euo pipefail

: "${GONIO_COORDINATOR:?set GONIO_COORDINATOR to HOST:PORT of the coordinator}"
worker="${GONIO_WORKER:-gonio-worker}"
threads="${SLURM_CPUS_PER_TASK:-1}"
name="slurm-${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-0}}-${SLURM_ARRAY_TASK_ID:-0}"
idle="${GONIO_EXIT_WHEN_IDLE:-120}"
security=()
if [ -n "${GONIO_TLS_CA:-}" ]; then security+=(--tls-ca "$GONIO_TLS_CA"); fi
if [ -n "${GONIO_TOKEN_FILE:-}" ]; then security+=(--token-file "$GONIO_TOKEN_FILE"); fi

# exec: the worker is the job's process, so Slurm's SIGTERM reaches it directly.
exec "$worker" --coordinator "$GONIO_COORDINATOR" --threads "$threads" --name "$name" \
    --exit-when-idle "$idle" "${security[@]}"
