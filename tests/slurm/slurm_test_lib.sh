# Shared by the Slurm tests (sourced): a local cluster (scripts/slurm/local-cluster.sh) started in
# a temp directory and stopped by PID on any exit, and waits on jobs. Exit 77 = ctest SKIP.
# The caller sets ROOT (the source tree) and WORK (a scratch directory for the test's files).

CLUSTER_SH="$ROOT/scripts/slurm/local-cluster.sh"
SUBMIT_SH="$ROOT/scripts/farm/slurm/submit.sh"
JOB_TIMEOUT=${SLURM_TEST_JOB_TIMEOUT:-120}
# The whole test stops itself (SIGTERM -> the EXIT trap stops the cluster) before ctest's TIMEOUT
# would kill it without the trap and leave the daemons running.
TEST_DEADLINE=${SLURM_TEST_DEADLINE:-240}

# The cluster directory is short (the munge socket path is limited) and outside the build tree.
CLUSTER_DIR=$(mktemp -d /tmp/vdb_bake-slurm.XXXXXX)
cluster_teardown() {
  local rc=$?
  pkill -P "$WATCHDOG" 2>/dev/null || true  # its sleep
  kill "$WATCHDOG" 2>/dev/null || true
  if [ $rc -ne 0 ] && [ $rc -ne 77 ] && [ -d "$CLUSTER_DIR/log" ]; then
    for f in "$CLUSTER_DIR"/log/slurmctld.log "$CLUSTER_DIR"/log/slurmd.log; do
      [ -f "$f" ] || continue
      echo "--- last lines of $f:"
      tail -n 15 "$f"
    done
  fi
  "$CLUSTER_SH" stop "$CLUSTER_DIR" >/dev/null 2>&1 || true
  rm -rf "$CLUSTER_DIR"
  exit $rc
}
trap cluster_teardown EXIT
trap 'echo "FAIL: interrupted (or over the ${TEST_DEADLINE}s deadline)" >&2; exit 130' INT TERM
sleep "$TEST_DEADLINE" </dev/null >/dev/null 2>&1 && kill -TERM $$ &
WATCHDOG=$!

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

cluster_start() {
  local rc=0 t0=$SECONDS
  "$CLUSTER_SH" start "$CLUSTER_DIR" 2>"$WORK/cluster_start.err" || rc=$?
  cat "$WORK/cluster_start.err" >&2
  if [ $rc -eq 77 ]; then
    echo "SKIP: $(tail -n 1 "$WORK/cluster_start.err")"
    # CI sets VDB_BAKE_REQUIRE_SLURM=1: there, where
    # install-deps.sh installed Slurm as root, a skip would hide a broken harness.
    if [ "${VDB_BAKE_REQUIRE_SLURM:-0}" = "1" ]; then
      fail "Slurm cannot start and VDB_BAKE_REQUIRE_SLURM=1"
    fi
    exit 77
  fi
  [ $rc -eq 0 ] || fail "the local cluster did not start (exit $rc)"
  eval "$("$CLUSTER_SH" env "$CLUSTER_DIR")"
  echo "cluster started in $((SECONDS - t0)) s"
}

job_states() {  # job_states ID: one "TASK STATE REASON" line per job (array: per task)
  scontrol -o show job "$1" 2>/dev/null | sed -E \
    's/.*JobId=([0-9]+).*JobState=([A-Z_]+) Reason=([^ ]+).*/\1 \2 \3/' || true
}
wait_done() {  # wait_done ID: until every task of job ID is in a final state; prints them
  local t0=$SECONDS states
  while :; do
    states=$(job_states "$1")
    if [ -n "$states" ] && ! echo "$states" | grep -qvE ' (COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED) '; then
      echo "$states"
      return 0
    fi
    if [ $((SECONDS - t0)) -ge "$JOB_TIMEOUT" ]; then
      echo "job $1 not finished after ${JOB_TIMEOUT}s:" >&2
      scontrol -o show job "$1" >&2 || true
      return 1
    fi
    sleep 0.25
  done
}
job_field() {  # job_field ID FIELD: the value of FIELD=... in scontrol show job ID (first task)
  scontrol -o show job "$1" | head -n 1 | tr ' ' '\n' | sed -n "s/^$2=//p"
}
requeue_and_wait() {  # requeue_and_wait ARRAYID_TASK: requeue a finished task, wait for its rerun
  local before after
  before=$(job_field "$1" Restarts)
  scontrol requeue "$1" || fail "scontrol requeue $1 refused"
  # Slurm makes a requeued job eligible only after a delay (~2 min); start it now.
  scontrol update jobid="$1" StartTime=now || fail "scontrol update $1 StartTime=now refused"
  local t0=$SECONDS
  while :; do
    after=$(job_field "$1" Restarts)
    if [ "$after" -gt "$before" ] && [ "$(job_field "$1" JobState)" = COMPLETED ]; then
      return 0
    fi
    [ $((SECONDS - t0)) -lt "$JOB_TIMEOUT" ] || fail "requeued $1 did not complete in ${JOB_TIMEOUT}s"
    sleep 0.25
  done
}
