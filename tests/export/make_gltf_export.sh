#!/usr/bin/env bash
# The glTF export tests' files (ctest fixture gltf_export), in WORK: a room with a sun through a
# window, a point light, a spot, a checker-textured floor and a camera built in Blender and
# exported by Blender's glTF exporter (tests/integration/gltf_roundtrip.py build: room.glb),
# baked (room.vdb), exported by `vdb_bake export` (lit.glb: the refined meshes with the baked
# light as COLOR_0) and rendered by `vdb_bake render --mode direct` from the file's camera
# (direct.exr), for tests/export/gltf_validate.js (the Khronos validator) and gltf_cycles.py
# (Blender's importer and Cycles). WORK/lm/ holds the same for the lightmap export: the room
# built with --lightmap-uv (a second UV map on the floor, ceiling, back and red walls, a box and
# an emissive panel; gltf_roundtrip.py checks room.glb has TEXCOORD_1 on exactly those), baked
# alike, exported with lightmaps (lit.glb) and with --no-lightmap (colors.glb: every triangle on
# COLOR_0), and its direct.exr. Exit 77 only when bpy cannot be installed here.
# Usage: make_gltf_export.sh VDB_BAKE WORK [WIDTH HEIGHT]   (direct.exr's size; default 96 64)
set -euo pipefail
VDB_BAKE=$1 WORK=$2 W=${3:-96} H=${4:-64}
. "$(dirname "$0")/../integration/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
HERE=$(cd "$(dirname "$0")" && pwd)
rm -rf "$WORK"
mkdir -p "$WORK"
# The build's own Cycles frame is not used here: 1 sample.
"$BPY_PYTHON" "$HERE/../integration/gltf_roundtrip.py" build "$WORK" --samples 1 --size $W $H
"$VDB_BAKE" bake "$WORK/room.glb" -o "$WORK/room.vdb" --resolution 96 --photons 2e6 --seed 1 --quiet
"$VDB_BAKE" export "$WORK/room.vdb" "$WORK/room.glb" -o "$WORK/lit.glb"
"$VDB_BAKE" render "$WORK/room.glb" --cache "$WORK/room.vdb" --mode direct --camera view \
  --width $W --height $H --spp 64 -o "$WORK/direct.exr" --quiet
# The lightmap export (tests/export/run_gltf_lightmap_cycles.sh).
LM=$WORK/lm
mkdir -p "$LM"
"$BPY_PYTHON" "$HERE/../integration/gltf_roundtrip.py" build "$LM" --samples 1 --size $W $H \
  --lightmap-uv
"$VDB_BAKE" bake "$LM/room.glb" -o "$LM/room.vdb" --resolution 96 --photons 2e6 --seed 1 --quiet
"$VDB_BAKE" export "$LM/room.vdb" "$LM/room.glb" -o "$LM/lit.glb"
"$VDB_BAKE" export "$LM/room.vdb" "$LM/room.glb" -o "$LM/colors.glb" --no-lightmap --quiet
"$VDB_BAKE" render "$LM/room.glb" --cache "$LM/room.vdb" --mode direct --camera view \
  --width $W --height $H --spp 64 -o "$LM/direct.exr" --quiet
