#!/usr/bin/env bash
# The voxelization of a farm bake, done once: the scene's unlit cache OUTDIR/voxels.vdb
# (`vdb_bake voxelize`, with each cluster's albedo), which every shard bakes into and the merge
# sums into (`bake --voxels`, `merge --voxels`) instead of voxelizing the scene again. Submitted
# by scripts/farm/slurm/submit.sh before the shard array, which waits for it
# (--dependency=afterok, --kill-on-invalid-dep=yes: if it fails, the shards and the merge are
# cancelled and no cache appears):
#   sbatch voxelize.sbatch SCENE OUTDIR [voxelize options: --resolution R or --voxel-size V]
# Environment: VDB_BAKE (the vdb_bake executable; default: vdb_bake on PATH). When Slurm gives the
# task CPUs (--cpus-per-task), the voxelization uses that many threads.
#SBATCH --job-name=vdb_bake-voxelize
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "voxelize.sbatch: usage: voxelize.sbatch SCENE OUTDIR [voxelize options]" >&2
  exit 2
fi
SCENE=$1
OUTDIR=$2
shift 2
VDB_BAKE=${VDB_BAKE:-vdb_bake}
threads=()
[ -n "${SLURM_CPUS_PER_TASK:-}" ] && threads=(--threads "$SLURM_CPUS_PER_TASK")
echo "voxelize.sbatch: $SCENE into $OUTDIR/voxels.vdb on $(hostname) (job ${SLURM_JOB_ID:-?})"
exec "$VDB_BAKE" voxelize "$SCENE" -o "$OUTDIR/voxels.vdb" "${threads[@]}" "$@"
