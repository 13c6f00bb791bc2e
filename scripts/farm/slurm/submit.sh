#!/usr/bin/env bash
# Submits a farm bake to Slurm: the scene's voxelization, once (OUTDIR/voxels.vdb), then K photon
# shards as one job array baking into it, then their exact merge into one cache, also into it; each
# job runs only when the one before succeeded (docs/USER_GUIDE.md, "A farm bake on Slurm").
#
# Usage:
#   scripts/farm/slurm/submit.sh SCENE OUTDIR --shards K [--throttle T] [--output FILE]
#       [--sbatch-arg ARG]... [--merge-arg ARG]... [-- BAKE OPTIONS]
#
#   SCENE            the scene file; OUTDIR  where the shards, logs/ and the cache go. Both must be
#                    on a filesystem every node sees at the same path (they are made absolute).
#   --shards K       number of array tasks (shards), 1 ... 100000
#   --throttle T     at most T shards run at once (sbatch --array=0-(K-1)%T; default: no limit)
#   --output FILE    the merged cache (default OUTDIR/bake.vdb)
#   --sbatch-arg ARG an sbatch option for both jobs, e.g. --sbatch-arg=--partition=render
#                    (repeatable). sbatch's own input variables (SBATCH_PARTITION,
#                    SBATCH_ACCOUNT, SBATCH_QOS, ...) apply too.
#   --merge-arg ARG  an option for `vdb_bake merge`, e.g. --merge-arg=--mip-levels=2 (repeatable)
#   BAKE OPTIONS     options of `vdb_bake bake` shared by every shard (--photons, --seed,
#                    --resolution, ...); the script adds --shard-index I/K, --shard and
#                    --voxels OUTDIR/voxels.vdb. The grid options (--resolution, --voxel-size) also
#                    go to the voxelize job.
#
# Environment: VDB_BAKE, the vdb_bake executable (default: vdb_bake on PATH), resolved here to an
# absolute path and passed to the jobs, which must see it at that path. The jobs get the rest of
# the submitting environment too (sbatch's default --export=ALL).
#
# Prints, on stdout, the three job ids as `voxelize_job=ID`, `shards_job=ID` and `merge_job=ID`
# (shell assignments); what was submitted goes to stderr. The array is submitted with --requeue (a
# shard whose node fails is run again and overwrites its file with the same bytes) and
# --dependency=afterok:<voxelize job>, the merge with --dependency=afterok:<array job>, both with
# --kill-on-invalid-dep=yes: a voxelization or a shard that fails cancels what follows, so no
# cache appears.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)

die() {
  echo "submit.sh: $*" >&2
  exit 2
}
usage() {
  sed -n '/^# Usage:/,/^#   BAKE OPTIONS/p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[ $# -ge 1 ] || usage
case "$1" in -h|--help) usage ;; esac
[ $# -ge 2 ] || die "needs SCENE and OUTDIR (--help for usage)"
SCENE=$1
OUTDIR=$2
shift 2
K=""
THROTTLE=""
OUTPUT=""
sbatch_args=()
merge_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --shards) [ $# -ge 2 ] || die "--shards needs a value"; K=$2; shift 2 ;;
    --shards=*) K=${1#*=}; shift ;;
    --throttle) [ $# -ge 2 ] || die "--throttle needs a value"; THROTTLE=$2; shift 2 ;;
    --throttle=*) THROTTLE=${1#*=}; shift ;;
    --output) [ $# -ge 2 ] || die "--output needs a value"; OUTPUT=$2; shift 2 ;;
    --output=*) OUTPUT=${1#*=}; shift ;;
    --sbatch-arg) [ $# -ge 2 ] || die "--sbatch-arg needs a value"; sbatch_args+=("$2"); shift 2 ;;
    --sbatch-arg=*) sbatch_args+=("${1#*=}"); shift ;;
    --merge-arg) [ $# -ge 2 ] || die "--merge-arg needs a value"; merge_args+=("$2"); shift 2 ;;
    --merge-arg=*) merge_args+=("${1#*=}"); shift ;;
    --) shift; break ;;
    *) die "unknown option '$1' (bake options go after --)" ;;
  esac
done
bake_args=("$@")

[ -n "$K" ] || die "--shards K is required"
[[ "$K" =~ ^[1-9][0-9]*$ ]] && [ "$K" -le 100000 ] || die "--shards: '$K' is not an integer in 1 ... 100000"
if [ -n "$THROTTLE" ]; then
  [[ "$THROTTLE" =~ ^[1-9][0-9]*$ ]] || die "--throttle: '$THROTTLE' is not a positive integer"
fi
[ -f "$SCENE" ] || die "scene file '$SCENE' does not exist"
for a in "${bake_args[@]}"; do
  case "$a" in
    -o|--output|--output=*|--shard|--shard=*|--shard-index|--shard-index=*|--voxels|--voxels=*)
      die "bake option '$a' is set by submit.sh (each shard writes OUTDIR/shard_I.vdbshard into OUTDIR/voxels.vdb)" ;;
  esac
done
# The grid options, for the voxelize job.
grid_args=()
for ((i = 0; i < ${#bake_args[@]}; i++)); do
  case "${bake_args[$i]}" in
    --resolution|--voxel-size) grid_args+=("${bake_args[$i]}" "${bake_args[$((i + 1))]:-}"); i=$((i + 1)) ;;
    --resolution=*|--voxel-size=*) grid_args+=("${bake_args[$i]}") ;;
  esac
done
command -v sbatch >/dev/null 2>&1 || die "sbatch not found (is this a Slurm submit host?)"
VDB_BAKE=${VDB_BAKE:-vdb_bake}
VDB_BAKE_ABS=$(command -v "$VDB_BAKE" 2>/dev/null) ||
  die "vdb_bake executable '$VDB_BAKE' not found (put it on PATH or set VDB_BAKE=/path/to/vdb_bake)"
VDB_BAKE_ABS=$(cd "$(dirname "$VDB_BAKE_ABS")" && pwd)/$(basename "$VDB_BAKE_ABS")

mkdir -p "$OUTDIR/logs"
OUTDIR=$(cd "$OUTDIR" && pwd)
SCENE=$(cd "$(dirname "$SCENE")" && pwd)/$(basename "$SCENE")
OUTPUT=${OUTPUT:-$OUTDIR/bake.vdb}
case "$OUTPUT" in /*) ;; *) OUTPUT=$PWD/$OUTPUT ;; esac

array="0-$((K - 1))${THROTTLE:+%$THROTTLE}"
VOXELS=$OUTDIR/voxels.vdb
# --parsable prints "ID" or "ID;CLUSTER".
voxelize_job=$(VDB_BAKE="$VDB_BAKE_ABS" sbatch --parsable \
  --output="$OUTDIR/logs/voxelize.out" "${sbatch_args[@]}" \
  "$HERE/voxelize.sbatch" "$SCENE" "$OUTDIR" "${grid_args[@]}")
voxelize_job=${voxelize_job%%;*}
echo "submit.sh: job $voxelize_job: voxelize $SCENE into $VOXELS" >&2
shards_job=$(VDB_BAKE="$VDB_BAKE_ABS" sbatch --parsable --array="$array" --requeue \
  --dependency="afterok:$voxelize_job" --kill-on-invalid-dep=yes \
  --output="$OUTDIR/logs/shard_%a.out" "${sbatch_args[@]}" \
  "$HERE/shard.sbatch" "$SCENE" "$OUTDIR" "$K" --voxels "$VOXELS" "${bake_args[@]}") || {
  scancel "$voxelize_job" || true
  die "the shard array was not submitted; cancelled the voxelization (job $voxelize_job)"
}
shards_job=${shards_job%%;*}
echo "submit.sh: job $shards_job: $K shards (array $array, --requeue) of $SCENE into $OUTDIR" \
  "after job $voxelize_job" >&2
merge_job=$(VDB_BAKE="$VDB_BAKE_ABS" sbatch --parsable \
  --dependency="afterok:$shards_job" --kill-on-invalid-dep=yes \
  --output="$OUTDIR/logs/merge.out" "${sbatch_args[@]}" \
  "$HERE/merge.sbatch" "$OUTPUT" "$OUTDIR" "$K" --voxels "$VOXELS" "${merge_args[@]}") || {
  scancel "$shards_job" "$voxelize_job" || true
  die "the merge job was not submitted; cancelled the voxelization and the shards (jobs $voxelize_job, $shards_job)"
}
merge_job=${merge_job%%;*}
echo "submit.sh: job $merge_job: merge into $OUTPUT after every shard of job $shards_job succeeded" >&2
echo "voxelize_job=$voxelize_job"
echo "shards_job=$shards_job"
echo "merge_job=$merge_job"
