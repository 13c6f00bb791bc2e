#!/usr/bin/env bash
# Self-test of the single-node Slurm cluster harness and of the farm scripts' job mechanics, with a
# stand-in for vdb_bake (a shell script: `voxelize` writes its -o file, `bake` refuses a missing
# --voxels file and writes "I/K" into its --shard file, `merge` joins the shards in order), so it
# needs no build: submit.sh refuses bad arguments by name; the voxelization, a 4-task array with a
# throttle of 2 and --requeue after it, and the dependent merge succeed, the grid options going to
# the voxelization; a failing shard cancels the merge (DependencyNeverSatisfied, no output); a
# failing voxelization cancels the shards and the merge; a requeued shard reruns and writes its
# file again; stop kills exactly the daemons it started. Skipped (exit 77) with the harness's reason where Slurm cannot start.
# Usage: cluster_harness_test.sh SOURCE_DIR WORK_DIR
set -euo pipefail
ROOT=$(cd "$1" && pwd)
WORK=$2
rm -rf "$WORK"
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
# shellcheck source=slurm_test_lib.sh
. "$ROOT/tests/slurm/slurm_test_lib.sh"

cat >"$WORK/fake_vdb_bake" <<'FAKE'
#!/usr/bin/env bash
# Stand-in for vdb_bake: the farm scripts' command lines, without the physics.
set -euo pipefail
cmd=$1; shift
if [ "$cmd" = voxelize ]; then
  if [ -n "${FAKE_FAIL_VOXELIZE:-}" ]; then
    echo "fake_vdb_bake: voxelize fails on purpose" >&2
    exit 3
  fi
  args="$*"
  while [ $# -gt 0 ]; do
    case "$1" in -o) out=$2; shift 2 ;; *) shift ;; esac
  done
  echo "voxels: $args" >"$out.tmp" && mv "$out.tmp" "$out"
elif [ "$cmd" = bake ]; then
  voxels=""
  while [ $# -gt 0 ]; do
    case "$1" in
      --shard-index) index=$2; shift 2 ;;
      --shard) out=$2; shift 2 ;;
      --voxels) voxels=$2; shift 2 ;;
      *) shift ;;
    esac
  done
  if [ -z "$voxels" ] || [ ! -f "$voxels" ]; then
    echo "fake_vdb_bake: shard $index has no voxels file '$voxels'" >&2
    exit 4
  fi
  if [ "${index%/*}" = "${FAKE_FAIL_SHARD:-none}" ]; then
    echo "fake_vdb_bake: shard $index fails on purpose" >&2
    exit 3
  fi
  echo "$index" >"$out.tmp" && mv "$out.tmp" "$out"
elif [ "$cmd" = merge ]; then
  shards=()
  while [ $# -gt 0 ]; do
    case "$1" in -o) out=$2; shift 2 ;; --voxels) shift 2 ;; *) shards+=("$1"); shift ;; esac
  done
  cat "${shards[@]}" >"$out.tmp" && mv "$out.tmp" "$out"
fi
FAKE
chmod +x "$WORK/fake_vdb_bake"
echo "scene" >"$WORK/scene.json"
export VDB_BAKE="$WORK/fake_vdb_bake"

t0=$SECONDS
cluster_start
pids=$(cat "$CLUSTER_DIR"/pids/*.pid)

# submit.sh refuses bad arguments by name, before it submits anything.
expect_refused() {  # expect_refused PATTERN ARGS...: submit.sh ARGS exits 2 saying PATTERN
  local pattern=$1 rc=0 err
  shift
  err=$("$SUBMIT_SH" "$@" 2>&1 >/dev/null) || rc=$?
  [ $rc -eq 2 ] && echo "$err" | grep -qF -- "$pattern" ||
    fail "submit.sh $* gave exit $rc, '$err' (expected 2 and '$pattern')"
}
expect_refused "--shards: '0' is not an integer" "$WORK/scene.json" "$WORK/x" --shards 0
expect_refused "--throttle: 'two'" "$WORK/scene.json" "$WORK/x" --shards 4 --throttle two
expect_refused "scene file '$WORK/none.json' does not exist" "$WORK/none.json" "$WORK/x" --shards 4
expect_refused "bake option '-o' is set by submit.sh" "$WORK/scene.json" "$WORK/x" --shards 4 -- -o a.vdb
expect_refused "bake option '--voxels' is set by submit.sh" "$WORK/scene.json" "$WORK/x" --shards 4 -- --voxels v.vdb
expect_refused "unknown option '--photons'" "$WORK/scene.json" "$WORK/x" --shards 4 --photons 5
VDB_BAKE=/nonexistent/vdb_bake expect_refused "'/nonexistent/vdb_bake' not found" \
  "$WORK/scene.json" "$WORK/x" --shards 4
[ ! -e "$WORK/x" ] || fail "a refused submit.sh created $WORK/x"
echo "ok: submit.sh refuses bad arguments"

# 1. The voxelization, four shards, at most two at once, then the merge.
ids=$("$SUBMIT_SH" "$WORK/scene.json" "$WORK/ok" --shards 4 --throttle 2 -- --photons 10 \
  --resolution 48)
eval "$ids"
states=$(wait_done "$voxelize_job") || fail "the voxelization did not finish"
echo "$states" | grep -q ' COMPLETED ' || fail "the voxelization did not complete: $states"
grep -q -- "--resolution 48" "$WORK/ok/voxels.vdb" ||
  fail "the voxelization was not given the grid options: $(cat "$WORK/ok/voxels.vdb")"
ok_shards=$shards_job
[ "$(job_field "$shards_job" ArrayTaskThrottle)" = 2 ] || fail "the array has no throttle of 2"
[ "$(job_field "$shards_job" Requeue)" = 1 ] || fail "the array is not requeueable"
states=$(wait_done "$shards_job") || fail "the shards did not finish"
[ "$(echo "$states" | grep -c ' COMPLETED ')" = 4 ] || fail "not 4 shards completed: $states"
states=$(wait_done "$merge_job") || fail "the merge did not finish"
echo "$states" | grep -q ' COMPLETED ' || fail "the merge did not complete: $states"
printf '0/4\n1/4\n2/4\n3/4\n' | cmp - "$WORK/ok/bake.vdb" || fail "merged output is not shards 0..3 in order"
echo "ok [$((SECONDS - t0)) s]: 4 shards (throttle 2) and the dependent merge completed"

# 2. Shard 2 fails: the merge is cancelled, never run, and writes nothing.
ids=$(FAKE_FAIL_SHARD=2 "$SUBMIT_SH" "$WORK/scene.json" "$WORK/bad" --shards 4 -- --photons 10)
eval "$ids"
states=$(wait_done "$shards_job") || fail "the shards did not finish"
echo "$states" | grep -q ' FAILED ' || fail "no shard failed: $states"
[ "$(job_field "${shards_job}_2" JobState)" = FAILED ] || fail "shard 2 is not FAILED"
states=$(wait_done "$merge_job") || fail "the merge did not finish"
echo "$states" | grep -q ' CANCELLED DependencyNeverSatisfied' ||
  fail "the merge was not cancelled for its dependency: $states"
[ ! -e "$WORK/bad/bake.vdb" ] || fail "a cancelled merge left $WORK/bad/bake.vdb"
[ -e "$WORK/bad/shard_1.vdbshard" ] && [ ! -e "$WORK/bad/shard_2.vdbshard" ] ||
  fail "expected shard 1 written and shard 2 missing"
echo "ok [$((SECONDS - t0)) s]: a failed shard cancelled the merge ($states)"

# 2b. The voxelization fails: the shards and the merge are cancelled, never run.
ids=$(FAKE_FAIL_VOXELIZE=1 "$SUBMIT_SH" "$WORK/scene.json" "$WORK/novox" --shards 2 -- --photons 10)
eval "$ids"
states=$(wait_done "$voxelize_job") || fail "the voxelization did not finish"
echo "$states" | grep -q ' FAILED ' || fail "the voxelization did not fail: $states"
states=$(wait_done "$shards_job") || fail "the shards did not finish"
echo "$states" | grep -q ' CANCELLED DependencyNeverSatisfied' ||
  fail "the shards were not cancelled for their dependency: $states"
states=$(wait_done "$merge_job") || fail "the merge did not finish"
echo "$states" | grep -q ' CANCELLED DependencyNeverSatisfied' ||
  fail "the merge was not cancelled for its dependency: $states"
[ ! -e "$WORK/novox/bake.vdb" ] && [ ! -e "$WORK/novox/shard_0.vdbshard" ] ||
  fail "a cancelled farm bake left files in $WORK/novox"
echo "ok [$((SECONDS - t0)) s]: a failed voxelization cancelled the shards and the merge"

# 3. Requeue a finished shard of run 1: it runs again and writes its file again.
cp "$WORK/ok/shard_1.vdbshard" "$WORK/shard_1.first"
rm "$WORK/ok/shard_1.vdbshard"
requeue_and_wait "${ok_shards}_1"
cmp "$WORK/shard_1.first" "$WORK/ok/shard_1.vdbshard" || fail "the requeued shard wrote another file"
echo "ok [$((SECONDS - t0)) s]: requeued shard ${ok_shards}_1 ran again and wrote the same file"

# 4. Stop: every daemon the harness started is gone.
"$CLUSTER_SH" stop "$CLUSTER_DIR"
for pid in $pids; do
  if [ -r "/proc/$pid/cmdline" ] && tr '\0' ' ' <"/proc/$pid/cmdline" | grep -qF "$CLUSTER_DIR/"; then
    fail "daemon $pid still runs after stop"
  fi
done
echo "ok [$((SECONDS - t0)) s]: stop ended the daemons ($(echo $pids))"
echo "PASS in $((SECONDS - t0)) s"
