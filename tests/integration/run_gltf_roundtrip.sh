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
VENV=${VDB_BAKE_BPY_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/bpy-venv}
if [ ! -x "$VENV/bin/python" ] || ! ls "$VENV"/.vdb_bake-bpy-* >/dev/null 2>&1; then
  if [ -f "$VENV.unavailable" ]; then
    echo "SKIP: Blender (bpy) cannot be installed here: $(cat "$VENV.unavailable")"
    exit 77
  fi
  echo "FAIL: no bpy venv at $VENV; run scripts/install-bpy.sh (scripts/install-deps.sh calls it)" >&2
  exit 1
fi
HERE=$(dirname "$0")
rm -rf "$WORK"
mkdir -p "$WORK"
W=96 H=64
"$VENV/bin/python" "$HERE/gltf_roundtrip.py" build "$WORK" --samples 512 --size $W $H
"$VDB_BAKE" bake "$WORK/room.glb" -o "$WORK/room.vdb" --resolution 96 --photons 2e6 --seed 1
"$VDB_BAKE" render "$WORK/room.glb" --cache "$WORK/room.vdb" --camera view \
  --width $W --height $H --spp 64 -o "$WORK/vdb_bake.exr"
exec "$VENV/bin/python" "$HERE/gltf_roundtrip.py" compare "$WORK/cycles.exr" "$WORK/vdb_bake.exr"
