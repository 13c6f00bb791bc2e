#!/usr/bin/env bash
# ctest wrapper for issue #30's interior (cycles_blender_interior.py): the materials issue's room
# with a window, a rectangular area light, a sun of 4 degrees through the window, a sky colour
# and light radii, built in Blender (the bpy venv of scripts/install-bpy.sh), written as a
# vdb_bake scene file by the add-on's scene writer (read from Blender itself, not a glTF export)
# and rendered by Cycles; the add-on's bake operator bakes it at the panel's defaults (writing the
# scene file itself), `vdb_bake render` renders that file with the bake at its defaults, and with
# its path tracer; both are compared with Cycles (cycles_area_lights_test.py's metrics and limits: mean
# within 3 %, each 4 x 4 region within 10 %). The scene writer must have no warning for this
# scene (everything in it translates). Exit 77 only when install-bpy.sh recorded that bpy cannot
# be installed here.
# Usage: run_cycles_blender_interior.sh VDB_BAKE WORK_DIR
set -euo pipefail
VDB_BAKE=$1
WORK=$2
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
HERE=$(dirname "$0")
rm -rf "$WORK"
mkdir -p "$WORK/user_scripts"
export BLENDER_USER_SCRIPTS="$WORK/user_scripts"  # where the add-on is installed
# 1024 spp (the issue's reference) at a quarter of the benchmark's pixels: ~60 s of Cycles.
W=128 H=96 SPP=1024
if ! "$BPY_PYTHON" "$HERE/cycles_blender_interior.py" --out "$WORK" --width $W --height $H \
    --samples $SPP --addon "$VDB_BAKE" > "$WORK/cycles_blender_interior.log" 2>&1; then
  tail -n 30 "$WORK/cycles_blender_interior.log" >&2
  echo "FAIL: cycles_blender_interior.py (log: $WORK/cycles_blender_interior.log)" >&2
  exit 1
fi
grep -E "^(wrote|warning:) " "$WORK/cycles_blender_interior.log"
if [ -s "$WORK/warnings.txt" ]; then
  echo "FAIL: the scene writer warned for a scene that translates whole:" >&2
  cat "$WORK/warnings.txt" >&2
  exit 1
fi
# The add-on baked room.vdb from room_scene.json at its defaults; the command line renders that
# file with it (the Blender camera is the file's first camera).
"$VDB_BAKE" render "$WORK/room_scene.json" --cache "$WORK/room.vdb" \
  --width $W --height $H -o "$WORK/vdb_bake.exr"
"$VDB_BAKE" render "$WORK/room_scene.json" --mode path --spp 256 \
  --width $W --height $H -o "$WORK/vdb_bake_path.exr"
exec "$BPY_PYTHON" "$HERE/cycles_area_lights_test.py" "$WORK/cycles_$SPP.exr" \
  "$WORK/vdb_bake.exr" --path "$WORK/vdb_bake_path.exr" --tag cycles_blender_interior
