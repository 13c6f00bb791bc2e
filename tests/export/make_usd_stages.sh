#!/usr/bin/env bash
# Writes the USD tests' stages (ctest fixture usd_stages) into WORK:
#   cornell.vdb, cornell.usda            the Cornell box (Blender-style grids), stage beside the bake
#   bakes/cornell_houdini.vdb,           --grid-style houdini --half (colour grid Cd), the stage in
#     stages/cornell_houdini.usda        another folder (filePath ../bakes/...)
#   lit/cornell_lit.usda                 the Cornell stage with the driver's --test-light primvars
#   textured/scene.json ...,             make_textured_scene.py's scene (texture, awkward names),
#     textured/textured.vdb, .usda       baked, its stage beside it
# and NAME.facts with the driver's report (points and triangles of the scene as loaded).
# Usage: make_usd_stages.sh VDB_BAKE USD_EXPORT_DRIVER SOURCE_DIR WORK
set -euo pipefail
vdb_bake=$1 driver=$2 src=$3 work=$4
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"
mkdir -p "$work/bakes" "$work/stages"
cornell=$src/data/cornell/cornell.json
"$vdb_bake" bake "$cornell" -o "$work/cornell.vdb" --resolution 32 --photons 2e4 --quiet
"$driver" "$work/cornell.vdb" "$cornell" -o "$work/cornell.usda" | tee "$work/cornell.facts"
mkdir -p "$work/lit"
"$driver" "$work/cornell.vdb" "$cornell" -o "$work/lit/cornell_lit.usda" --test-light
"$vdb_bake" bake "$cornell" -o "$work/bakes/cornell_houdini.vdb" --resolution 32 --photons 2e4 \
  --grid-style houdini --half --quiet
"$driver" "$work/bakes/cornell_houdini.vdb" "$cornell" -o "$work/stages/cornell_houdini.usda" |
  tee "$work/cornell_houdini.facts"
"$here/make_textured_scene.py" "$work/textured"
"$vdb_bake" bake "$work/textured/scene.json" -o "$work/textured/textured.vdb" --resolution 16 \
  --photons 1e4 --quiet
"$driver" "$work/textured/textured.vdb" "$work/textured/scene.json" \
  -o "$work/textured/textured.usda" | tee "$work/textured.facts"
