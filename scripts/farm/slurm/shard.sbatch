#!/usr/bin/env bash
# One shard of a farm bake, as a Slurm array task: photons [floor(I*N/K), floor((I+1)*N/K)) of
# the N given by --photons, with I = $SLURM_ARRAY_TASK_ID, into OUTDIR/shard_I.vdbshard (written
# atomically by vdb_bake, so a requeued task overwrites it with the same bytes).
# Submitted by scripts/farm/slurm/submit.sh (docs/USER_GUIDE.md, "A farm bake on Slurm"):
#   sbatch --array=0-$((K-1)) shard.sbatch SCENE OUTDIR K [bake options]
# Environment: VDB_BAKE (the vdb_bake executable; default: vdb_bake on PATH). When Slurm gives the
# task CPUs (--cpus-per-task) and the bake options have no --threads, the bake uses that many.
#SBATCH --job-name=vdb_bake-shard
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "shard.sbatch: usage: shard.sbatch SCENE OUTDIR K [bake options]" >&2
  exit 2
fi
SCENE=$1
OUTDIR=$2
K=$3
shift 3
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "shard.sbatch: SLURM_ARRAY_TASK_ID is not set: submit it as an array (sbatch --array=0-$((K - 1)))" >&2
  exit 2
fi
I=$SLURM_ARRAY_TASK_ID
VDB_BAKE=${VDB_BAKE:-vdb_bake}

threads=()
if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then
  threads=(--threads "$SLURM_CPUS_PER_TASK")
  for a in "$@"; do
    case "$a" in --threads|--threads=*) threads=() ;; esac
  done
fi

echo "shard.sbatch: shard $I/$K of $SCENE on $(hostname) (job ${SLURM_JOB_ID:-?}," \
  "restart ${SLURM_RESTART_COUNT:-0})"
exec "$VDB_BAKE" bake "$SCENE" --shard-index "$I/$K" --shard "$OUTDIR/shard_$I.vdbshard" \
  "${threads[@]}" "$@"
