#!/usr/bin/env bash
# ctest wrapper for gltf_roundtrip.py (issue #19, "the round trip, measured"): builds a room in
# Blender (the bpy venv of scripts/install-bpy.sh), exports it with Blender's glTF exporter,
# renders it with Cycles, bakes and renders the .glb with vdb_bake from the file's own camera
# and lights, and compares the two images. Exit 77 (ctest SKIP_RETURN_CODE) only when
# install-bpy.sh recorded that bpy cannot be installed here.
# Usage: run_gltf_roundtrip.sh VDB_BAKE WORK_DIR
set -euo pipefail
VDB_BAKE=$1
WORK=$2
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
HERE=$(dirname "$0")
rm -rf "$WORK"
mkdir -p "$WORK"
W=96 H=64
"$BPY_PYTHON" "$HERE/gltf_roundtrip.py" build "$WORK" --samples 512 --size $W $H
"$VDB_BAKE" bake "$WORK/room.glb" -o "$WORK/room.vdb" --resolution 96 --photons 2e6 --seed 1
"$VDB_BAKE" render "$WORK/room.glb" --cache "$WORK/room.vdb" --camera view \
  --width $W --height $H --spp 64 -o "$WORK/vdb_bake.exr"
exec "$BPY_PYTHON" "$HERE/gltf_roundtrip.py" compare "$WORK/cycles.exr" "$WORK/vdb_bake.exr"
