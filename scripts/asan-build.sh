#!/usr/bin/env bash
# The one instrumented build the ASan+UBSan suite and the fuzz targets share (build-asan/):
# clang, -O1 -g1, AddressSanitizer + UndefinedBehaviorSanitizer on vdb_bake's own code, and
# libFuzzer's coverage instrumentation (-fsanitize=fuzzer-no-link), so the fuzz targets link the
# same objects the suite was tested with and CI compiles the library once for both steps
# (docs/RELIABILITY.md, "CI"). Its library is a unity build, as every build's is (VDB_BAKE_UNITY).
# Usage: scripts/asan-build.sh TARGET...   (builds only those targets)
set -euo pipefail
cd "$(dirname "$0")/.."
export CCACHE_BASEDIR="$PWD"
export CCACHE_NOHASHDIR=true
# The UBSan ignore list is passed by a relative path ccache does not read: hash its contents.
export CCACHE_EXTRAFILES="$PWD/tests/sanitize/ubsan_ignore.txt"
cmake -S . -B build-asan -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DVDB_BAKE_SANITIZE=address,undefined \
  -DVDB_BAKE_FUZZ=ON -DVDB_BAKE_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan --parallel "$(nproc)" --target "$@"
