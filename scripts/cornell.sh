#!/usr/bin/env bash
# README command 1: install dependencies, build (Release), and run the main job on the bundled
# Cornell box: voxelize it into out/cornell.vdb and describe the result.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh build-release Release
mkdir -p out
./build-release/tools/vdb_bake/vdb_bake voxelize data/cornell/cornell.json -o out/cornell.vdb
./build-release/tools/vdb_bake/vdb_bake inspect out/cornell.vdb
