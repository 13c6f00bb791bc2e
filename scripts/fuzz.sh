#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan+UBSan, in build-asan/: scripts/asan-build.sh) and runs
# each for a bounded time.
# Usage: scripts/fuzz.sh [TARGET...]   (default: scene_json mesh_import cache_load)
#   FUZZ_SECONDS=60   seconds per target (run longer for a real campaign: FUZZ_SECONDS=3600)
#   FUZZ_JOBS=1       parallel fuzzing processes per target (libFuzzer -fork)
#   FUZZ_RUNS=N       stop after N inputs instead (with FUZZ_SEED, a fixed seed: nearly the same
#   FUZZ_SEED=S       inputs each run, not exactly (see .ci/run); .ci/run uses both)
# Seeds come from tests/fuzz/corpus/<target>/ (read-only); inputs found while fuzzing are kept in
# build-fuzz/corpus/<target>/ and crashes in build-fuzz/artifacts/. Exit status non-zero when a
# target crashed; a crash must become a regression test in the gtest suite (see
# docs/RELIABILITY.md).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${FUZZ_SECONDS:-60}
JOBS=${FUZZ_JOBS:-1}
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=(scene_json mesh_import cache_load)
# The targets link the objects of the ASan+UBSan suite's build (build-asan/, compiled with libFuzzer's
# coverage instrumentation too): after scripts/sanitize.sh asan only the fuzz targets are built.
scripts/asan-build.sh "${TARGETS[@]/#/fuzz_}"
FUZZ_BIN=build-asan/tests/fuzz

export ASAN_OPTIONS="detect_leaks=0:halt_on_error=1"  # leak checks run in scripts/sanitize.sh
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
mkdir -p build-fuzz/artifacts
FORK_ARGS=()
[ "$JOBS" -gt 1 ] && FORK_ARGS=(-fork="$JOBS")
LIMIT_ARGS=(-max_total_time="$SECONDS_PER_TARGET")
[ -n "${FUZZ_RUNS:-}" ] && LIMIT_ARGS=(-runs="$FUZZ_RUNS")
[ -n "${FUZZ_SEED:-}" ] && LIMIT_ARGS+=(-seed="$FUZZ_SEED")
status=0
for t in "${TARGETS[@]}"; do
  mkdir -p "build-fuzz/corpus/$t"
  log="build-fuzz/fuzz_$t.log"
  if [ -n "${FUZZ_RUNS:-}" ]; then echo "fuzz: $t for $FUZZ_RUNS inputs"; else echo "fuzz: $t for ${SECONDS_PER_TARGET}s"; fi
  t0=$SECONDS
  if "$FUZZ_BIN"/fuzz_"$t" "build-fuzz/corpus/$t" "tests/fuzz/corpus/$t" \
       "${LIMIT_ARGS[@]}" -timeout=20 -rss_limit_mb=2048 -max_len=262144 \
       -print_final_stats=1 "${FORK_ARGS[@]}" \
       -artifact_prefix="build-fuzz/artifacts/$t-" >"$log" 2>&1; then
    runs=$(grep -Eo 'stat::number_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' | tail -1 || true)
    [ -z "$runs" ] && runs=$(grep -Eo '#[0-9]+' "$log" | tail -1 | tr -d '#')
    echo "fuzz: $t: ${runs:-?} inputs run in $((SECONDS - t0))s, no crash"
  else
    status=1
    echo "fuzz: $t: CRASH (see $log and build-fuzz/artifacts/$t-*)"
    grep -E "ERROR|SUMMARY|Test unit written" "$log" | head -5
  fi
done
exit $status
