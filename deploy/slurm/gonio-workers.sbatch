#!/bin/bash
# gonio workers as a Slurm job array, one worker per array task, against a running coordinator:
#   GONIO_COORDINATOR=coord.example.org:50051 sbatch --array=0-31 --cpus-per-task=8 \
#       deploy/slurm/gonio-workers.sbatch
# Each worker traces with SLURM_CPUS_PER_TASK threads and is named after the job and the array
# task (slurm-JOB-TASK, as `gonio workers` shows it). Workers run until the job's time limit or
# `scancel`: Slurm then sends SIGTERM, the worker hands its task back (re-queued at once, the
# attempt not counted) and exits 0; --signal below gives the same warning before the time limit.
# GONIO_WORKER names the binary when it is not on PATH.
#SBATCH --job-name=gonio-workers
#SBATCH --array=0-1
#SBATCH --cpus-per-task=1
#SBATCH --signal=B:TERM@60
#SBATCH --output=gonio-worker-%A_%a.log
set -euo pipefail

: "${GONIO_COORDINATOR:?set GONIO_COORDINATOR to HOST:PORT of the coordinator}"
worker="${GONIO_WORKER:-gonio-worker}"
threads="${SLURM_CPUS_PER_TASK:-1}"
name="slurm-${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-0}}-${SLURM_ARRAY_TASK_ID:-0}"

# exec: the worker is the job's process, so Slurm's SIGTERM reaches it directly.
exec "$worker" --coordinator "$GONIO_COORDINATOR" --threads "$threads" --name "$name"
