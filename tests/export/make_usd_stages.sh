#!/usr/bin/env bash
# Writes the USD tests' stages (ctest fixture usd_stages) into WORK:
#   cornell.vdb, cornell.usda            the Cornell box (Blender-style grids), stage beside the bake
#   bakes/cornell_houdini.vdb,           --grid-style houdini --half (colour grid Cd), the stage in
#     stages/cornell_houdini.usda        another folder (filePath ../bakes/...)
#   lit/cornell_lit.usda                 the Cornell stage refined and lit by the bake (--max-triangles 2000)
#   textured/scene.json ...,             make_textured_scene.py's scene (texture, awkward names),
#     textured/textured.vdb, .usda       baked, its stage beside it
# and NAME.facts with vdb_bake export's report (points and triangles of the stage's mesh).
# Usage: make_usd_stages.sh VDB_BAKE SOURCE_DIR WORK
set -euo pipefail
vdb_bake=$1 src=$2 work=$3
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"
mkdir -p "$work/bakes" "$work/stages"
cornell=$src/data/cornell/cornell.json
"$vdb_bake" bake "$cornell" -o "$work/cornell.vdb" --resolution 32 --photons 2e4 --quiet
"$vdb_bake" export "$work/cornell.vdb" "$cornell" -o "$work/cornell.usda" --no-refine |
  tee "$work/cornell.facts"
mkdir -p "$work/lit"
"$vdb_bake" export "$work/cornell.vdb" "$cornell" -o "$work/lit/cornell_lit.usda" \
  --max-triangles 2000 | tee "$work/lit/cornell_lit.facts"
"$vdb_bake" bake "$cornell" -o "$work/bakes/cornell_houdini.vdb" --resolution 32 --photons 2e4 \
  --grid-style houdini --half --quiet
"$vdb_bake" export "$work/bakes/cornell_houdini.vdb" "$cornell" -o "$work/stages/cornell_houdini.usda" --no-refine |
  tee "$work/cornell_houdini.facts"
"$here/make_textured_scene.py" "$work/textured"
"$vdb_bake" bake "$work/textured/scene.json" -o "$work/textured/textured.vdb" --resolution 16 \
  --photons 1e4 --quiet
"$vdb_bake" export "$work/textured/textured.vdb" "$work/textured/scene.json" \
  -o "$work/textured/textured.usda" --no-refine | tee "$work/textured.facts"
