#!/usr/bin/env bash
# The merge of a farm bake: sums the K shards OUTDIR/shard_0.vdbshard ... shard_(K-1).vdbshard
# exactly into one normal cache OUTPUT (vdb_bake merge refuses a missing, overlapping or
# mismatched shard, naming it). Submitted by scripts/farm/slurm/submit.sh after the shard array,
# with --dependency=afterok:<array job> --kill-on-invalid-dep=yes, so a failed shard cancels it:
#   sbatch merge.sbatch OUTPUT OUTDIR K [merge options, e.g. --mip-levels 2 --half]
# Environment: VDB_BAKE (the vdb_bake executable; default: vdb_bake on PATH).
#SBATCH --job-name=vdb_bake-merge
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "merge.sbatch: usage: merge.sbatch OUTPUT OUTDIR K [merge options]" >&2
  exit 2
fi
OUTPUT=$1
OUTDIR=$2
K=$3
shift 3
VDB_BAKE=${VDB_BAKE:-vdb_bake}
shards=()
for ((i = 0; i < K; i++)); do
  shards+=("$OUTDIR/shard_$i.vdbshard")
done
echo "merge.sbatch: $K shards of $OUTDIR into $OUTPUT on $(hostname) (job ${SLURM_JOB_ID:-?})"
exec "$VDB_BAKE" merge "${shards[@]}" -o "$OUTPUT" "$@"
