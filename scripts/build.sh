#!/usr/bin/env bash
# Configures and builds vdb_bake. Usage: scripts/build.sh [BUILD_DIR] [BUILD_TYPE]
# Defaults: build/ and RelWithDebInfo. Extra CMake arguments may be given in CMAKE_ARGS, and
# BUILD_TARGETS limits the build to those targets (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-build}
BUILD_TYPE=${2:-RelWithDebInfo}
# Let ccache share results between clones in different directories (CI builds a fresh clone).
export CCACHE_BASEDIR="$PWD"
export CCACHE_NOHASHDIR=true
# shellcheck disable=SC2086
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="$BUILD_TYPE" ${CMAKE_ARGS:-}
# shellcheck disable=SC2086
cmake --build "$BUILD_DIR" --parallel "$(nproc)" ${BUILD_TARGETS:+--target $BUILD_TARGETS}
