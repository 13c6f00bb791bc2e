#!/usr/bin/env bash
# README command 1: install dependencies, build (Release), and run the main job on the bundled
# Cornell box: bake it (voxelize + photons) into out/cornell.vdb, describe the cache, and render
# it with final gather to out/cornell.png and out/cornell.exr. Also builds the Python module
# (build-release/python: `PYTHONPATH=build-release/python /usr/bin/python3 -c "import vdb_bake"`).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
# The tool and the Python module only: no tests, no benchmarks.
BUILD_TARGETS="vdb_bake vdb_bake_python" scripts/build.sh build-release Release
mkdir -p out
bin=./build-release/tools/vdb_bake/vdb_bake
$bin bake data/cornell/cornell.json -o out/cornell.vdb --stats out/cornell_bake.json
$bin inspect out/cornell.vdb
$bin render data/cornell/cornell.json --cache out/cornell.vdb -o out/cornell.png -o out/cornell.exr \
  --stats out/cornell_render.json
