#!/usr/bin/env bash
# Issue #18, "Test on a real cluster": a farm bake of the bundled Cornell box on a single-node
# Slurm cluster started here (scripts/slurm/local-cluster.sh), through the farm scripts
# (scripts/farm/slurm/submit.sh): the voxelization once (voxels.vdb), 4 shards of 10000 photons
# (2500 each, not a multiple of the 1024-photon batch) at most 2 at once baking into it, then the
# dependent merge into it (bake --voxels, merge --voxels; issue #33). Checks:
#   - the merged cache's grids are bit-identical to a single-process bake of the same photons
#     (tests/slurm/vdb_grid_compare.cpp; the files differ only in file metadata such as the
#     command line and the shard list), and so is a tree merge (merge --partial of two shards);
#   - a requeued shard (scontrol requeue) writes its file again, byte for byte;
#   - a failing shard (the real vdb_bake given a bad flag on one index) cancels the merge
#     (CANCELLED, DependencyNeverSatisfied) and leaves no cache and no file for that shard;
#   - `vdb_bake merge` refuses a gap (naming the missing photon range) and an overlap.
# Skipped (exit 77) with the harness's reason where Slurm cannot start.
# Usage: farm_bake_test.sh SOURCE_DIR WORK_DIR VDB_BAKE VDB_GRID_COMPARE
set -euo pipefail
ROOT=$(cd "$1" && pwd)
WORK=$2
REAL_VDB_BAKE=$3
COMPARE=$4
rm -rf "$WORK"
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
# shellcheck source=slurm_test_lib.sh
. "$ROOT/tests/slurm/slurm_test_lib.sh"

SCENE=$ROOT/data/cornell/cornell.json
N=10000
BAKE_OPTS=(--photons "$N" --resolution 24 --seed 3 --quiet)
"$REAL_VDB_BAKE" bake --help | grep -q -- '--shard-index' ||
  fail "$REAL_VDB_BAKE has no bake --shard-index (the shard CLI of issue #18)"

t0=$SECONDS
cluster_start
export VDB_BAKE=$REAL_VDB_BAKE

# 1. The farm bake, and meanwhile the same photons in one process.
ids=$("$SUBMIT_SH" "$SCENE" "$WORK/farm" --shards 4 --throttle 2 -- "${BAKE_OPTS[@]}")
eval "$ids"
farm_shards=$shards_job
"$REAL_VDB_BAKE" bake "$SCENE" -o "$WORK/single.vdb" "${BAKE_OPTS[@]}"
states=$(wait_done "$farm_shards") || fail "the shards did not finish"
[ "$(echo "$states" | grep -c ' COMPLETED ')" = 4 ] || {
  cat "$WORK"/farm/logs/shard_*.out >&2
  fail "not all 4 shards completed: $states"
}
states=$(wait_done "$merge_job") || fail "the merge did not finish"
echo "$states" | grep -q ' COMPLETED ' || {
  cat "$WORK/farm/logs/merge.out" >&2
  fail "the merge did not complete: $states"
}
echo "ok [$((SECONDS - t0)) s]: 4 shards and the merge completed on Slurm (jobs $farm_shards, $merge_job)"
"$COMPARE" "$WORK/farm/bake.vdb" "$WORK/single.vdb" --same-meta photons --same-meta seed \
  --same-meta radius --same-meta voxel_size --same-meta scene_hash ||
  fail "the merged cache differs from the single-process bake"
# The comparison can fail: another seed gives other grids.
"$REAL_VDB_BAKE" bake "$SCENE" -o "$WORK/other_seed.vdb" --photons "$N" --resolution 24 --seed 4 --quiet
if "$COMPARE" "$WORK/single.vdb" "$WORK/other_seed.vdb" 2>/dev/null; then
  fail "vdb_grid_compare finds no difference between seeds 3 and 4"
fi
echo "ok [$((SECONDS - t0)) s]: merged grids bit-identical to the single-process bake"

# A tree merge: shards 0 and 1 into a partial shard, then that with 2 and 3.
"$REAL_VDB_BAKE" merge --partial "$WORK/farm/shard_0.vdbshard" "$WORK/farm/shard_1.vdbshard" \
  -o "$WORK/shard_01.vdbshard" --quiet
"$REAL_VDB_BAKE" merge "$WORK/shard_01.vdbshard" "$WORK/farm/shard_2.vdbshard" \
  "$WORK/farm/shard_3.vdbshard" -o "$WORK/tree.vdb" --quiet
"$COMPARE" "$WORK/tree.vdb" "$WORK/single.vdb" --same-meta photons ||
  fail "the tree merge differs from the single-process bake"
echo "ok [$((SECONDS - t0)) s]: a tree merge (--partial) gives the same grids"

# 2. Requeue shard 1: it runs again and writes the same bytes.
mv "$WORK/farm/shard_1.vdbshard" "$WORK/shard_1.first"
requeue_and_wait "${farm_shards}_1"
cmp "$WORK/shard_1.first" "$WORK/farm/shard_1.vdbshard" ||
  fail "requeued shard ${farm_shards}_1 wrote different bytes"
echo "ok [$((SECONDS - t0)) s]: requeued shard ${farm_shards}_1 reproduced its file byte for byte"

# 3. Shard 2 fails (vdb_bake rejects a bad flag): the merge is cancelled and nothing is written.
cat >"$WORK/vdb_bake_failing_2" <<EOF
#!/usr/bin/env bash
if [ "\${SLURM_ARRAY_TASK_ID:-}" = 2 ]; then exec "$REAL_VDB_BAKE" "\$@" --no-such-flag; fi
exec "$REAL_VDB_BAKE" "\$@"
EOF
chmod +x "$WORK/vdb_bake_failing_2"
ids=$(VDB_BAKE="$WORK/vdb_bake_failing_2" "$SUBMIT_SH" "$SCENE" "$WORK/bad" --shards 4 -- "${BAKE_OPTS[@]}")
eval "$ids"
states=$(wait_done "$shards_job") || fail "the shards did not finish"
[ "$(job_field "${shards_job}_2" JobState)" = FAILED ] || fail "shard 2 is not FAILED: $states"
grep -q -- '--no-such-flag' "$WORK/bad/logs/shard_2.out" ||
  fail "shard 2's log does not name the bad flag: $(cat "$WORK/bad/logs/shard_2.out")"
states=$(wait_done "$merge_job") || fail "the merge did not finish"
echo "$states" | grep -q ' CANCELLED DependencyNeverSatisfied' ||
  fail "the merge was not cancelled for its dependency: $states"
[ ! -e "$WORK/bad/bake.vdb" ] || fail "the cancelled merge left $WORK/bad/bake.vdb"
[ ! -e "$WORK/bad/shard_2.vdbshard" ] || fail "the failed shard left a file"
[ -e "$WORK/bad/shard_1.vdbshard" ] || fail "shard 1 of the failing run wrote no file"
echo "ok [$((SECONDS - t0)) s]: a failed shard cancelled the merge ($states), no output"

# 4. merge refuses a gap and an overlap, naming them, and writes nothing.
rc=0
"$REAL_VDB_BAKE" merge "$WORK/farm/shard_0.vdbshard" "$WORK/farm/shard_1.vdbshard" \
  "$WORK/farm/shard_3.vdbshard" -o "$WORK/gap.vdb" 2>"$WORK/gap.err" || rc=$?
[ $rc -ne 0 ] || fail "merge accepted shards 0, 1, 3 of 4"
grep -q 'missing' "$WORK/gap.err" && grep -q '5000' "$WORK/gap.err" && grep -q '7500' "$WORK/gap.err" ||
  fail "the gap message does not name the missing photons [5000, 7500): $(cat "$WORK/gap.err")"
[ ! -e "$WORK/gap.vdb" ] || fail "a refused merge wrote $WORK/gap.vdb"
echo "ok: merge refuses the gap: $(cat "$WORK/gap.err")"
"$REAL_VDB_BAKE" bake "$SCENE" --shard-index 0/2 --shard "$WORK/half_0.vdbshard" "${BAKE_OPTS[@]}"
rc=0
"$REAL_VDB_BAKE" merge "$WORK/half_0.vdbshard" "$WORK/farm/shard_1.vdbshard" \
  "$WORK/farm/shard_2.vdbshard" "$WORK/farm/shard_3.vdbshard" -o "$WORK/overlap.vdb" \
  2>"$WORK/overlap.err" || rc=$?
[ $rc -ne 0 ] || fail "merge accepted photons [0, 5000) with [2500, 10000)"
grep -qi 'overlap' "$WORK/overlap.err" && grep -q '2500' "$WORK/overlap.err" ||
  fail "the overlap message does not name the overlap [2500, 5000): $(cat "$WORK/overlap.err")"
[ ! -e "$WORK/overlap.vdb" ] || fail "a refused merge wrote $WORK/overlap.vdb"
echo "ok: merge refuses the overlap: $(cat "$WORK/overlap.err")"
echo "PASS in $((SECONDS - t0)) s"
