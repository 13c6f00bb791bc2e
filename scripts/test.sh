#!/usr/bin/env bash
# README command 2: install dependencies, build (RelWithDebInfo) and run the whole test suite.
# Tests labelled "heavy" run only with VDB_BAKE_HEAVY=1.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh build RelWithDebInfo
cd build
if [ "${VDB_BAKE_HEAVY:-0}" = "1" ]; then
  ctest --output-on-failure -j "$(nproc)"
else
  ctest --output-on-failure -j "$(nproc)" -LE heavy
fi
