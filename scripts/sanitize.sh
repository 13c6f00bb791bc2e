#!/usr/bin/env bash
# Builds vdb_bake under sanitizers (-O1 -g1: line tables for the stack traces, no variable info,
# which cut the build by a quarter; only the CLI and the test binary) and runs tests:
#   asan: the whole suite (unit and CLI tests; the CLI is instrumented too) under
#         AddressSanitizer + UndefinedBehaviorSanitizer, in build-asan/, built by clang through
#         scripts/asan-build.sh, whose objects the fuzz targets (scripts/fuzz.sh) link too
#   tsan: the multi-threaded bake/render/voxelize tests and the determinism tests under
#         ThreadSanitizer, in build-tsan/ (small sizes; the test binary holds only their files,
#         tests/CMakeLists.txt), with a TSan-built libtbb from Debian's own oneTBB source
#         (scripts/tsan-tbb.sh) so TBB's fork/join edges are visible
# Usage: scripts/sanitize.sh [asan|tsan|all]   (default all). Exit status non-zero on a finding.
set -euo pipefail
cd "$(dirname "$0")/.."
WHICH=${1:-all}
export CCACHE_BASEDIR="$PWD"
export CCACHE_NOHASHDIR=true
JOBS=$(nproc)

run_asan() {
  scripts/asan-build.sh vdb_bake vdb_bake_tests vdb_bake_image_tests
  # detect_leaks stays on: the suite is leak-clean with Debian's OpenVDB/TBB/Embree.
  # new_delete_type_mismatch=0: Debian's OpenImageIO 2.4 frees its TextureSystem with a sized
  # delete of the wrong size inside the library (TextureSystem::destroy; tests/scene/texture_test.cpp
  # calls it, OIIO's lookups being the reference of ours), and ASan cannot scope that check to one
  # library.
  export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:exitcode=86:new_delete_type_mismatch=0"
  export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
  export LSAN_OPTIONS="suppressions=$PWD/tests/sanitize/lsan.supp"
  # The flag sweep (FlagSweep.*: ~1,350 CLI runs, several times slower instrumented) runs
  # natively in README command 2 only.
  # Texture.TruncatedPngIsRefusedAtLoad and Texture.ABrokenPngIsOneErrorLine also: OpenImageIO
  # 2.4's PNG reader leaks its error string when libpng longjmps out of a truncated file
  # (PNGInput::PngReadCallback -> geterror), and the fast unwinder stops in libstdc++, so an LSan
  # suppression cannot name it.
  # clients.cycles_*: a Cycles reference render (Blender, not sanitized) and a vdb_bake bake and
  # render at its defaults of a glTF or JSON room, ~5 min under ASan; the same CLI paths on a
  # Blender-exported room run sanitized in clients.gltf_roundtrip.
  # clients.blender_*_bpy5: the Blender tests again on Blender 5; the CLI runs they make are the
  # 4.5 tests' (sanitized here), Blender is not sanitized.
  (cd build-asan && ctest --output-on-failure -j "$JOBS" -LE heavy \
     -E '^(FlagSweep[.]|clients[.]cycles_|clients[.]blender_[a-z_]+_bpy5$|Texture[.](TruncatedPngIsRefusedAtLoad|ABrokenPngIsOneErrorLine)$)')
}

run_tsan() {
  local tbb_lib
  tbb_lib=$(scripts/tsan-tbb.sh | tail -1)
  cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DVDB_BAKE_SANITIZE=thread \
    -DVDB_BAKE_BUILD_BENCH=OFF >/dev/null
  cmake --build build-tsan --parallel "$JOBS" --target vdb_bake vdb_bake_tests
  # libopenvdb and libembree3 load the same libtbb.so.12, so all of TBB is the instrumented one.
  export LD_LIBRARY_PATH="$tbb_lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  # ldd's output is captured before the grep: with pipefail, `ldd | grep -q` fails whenever grep
  # exits at its match while ldd is still writing (SIGPIPE; it was ~260 lines when the test binary
  # linked OpenImageIO), which is how CI failed on stop 25.
  local libs
  libs=$(ldd build-tsan/tests/vdb_bake_tests)
  if ! grep -q "$tbb_lib/libtbb.so" <<<"$libs"; then
    echo "sanitize: the TSan build of libtbb in $tbb_lib is not picked up" >&2
    exit 1
  fi
  # atexit_sleep_ms=0: TSan otherwise sleeps 1 s in every exit of a multi-threaded process (to
  # catch late races), which alone breaks the interrupt tests' 2 s stop deadline under TSan.
  export TSAN_OPTIONS="halt_on_error=1:exitcode=66:second_deadlock_stack=1:atexit_sleep_ms=0:suppressions=$PWD/tests/sanitize/tsan.supp"
  # Multi-threaded paths: voxelization, the photon pass, rendering, the library determinism tests
  # (1 vs 2 threads), the kd-tree baselines, and the CLI bake, bake-then-render and interrupt runs
  # (the CLI binary is instrumented too). CliDeterminism (eleven full CLI runs) is left to asan to
  # keep CI within its budget; the same thread counts are compared by PhotonDeterminism/Render*.
  # Left out: CliInterrupt.SigtermWhileBlockedInANonPollingStage. Under TSan the SIGTERM handler
  # never runs while the main thread is blocked in read(2) on the test's silent FIFO (seen: the
  # main thread stays in pipe_read, the watchdog in its semaphore wait; TSan defers asynchronous
  # signals to its own safe points - why this read is not one was not diagnosed). The test runs in
  # the default suite and under asan.
  build-tsan/tests/vdb_bake_tests \
    --gtest_filter='Voxelize*:Photon*:Render*:PhotonMap*:Cli.Bake*:Cli.RenderWithKdTreeBackends:CliInterrupt*-CliInterrupt.SigtermWhileBlockedInANonPollingStage'
}

case "$WHICH" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  *) echo "usage: scripts/sanitize.sh [asan|tsan|all]" >&2; exit 2 ;;
esac
