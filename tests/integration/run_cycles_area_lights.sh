#!/usr/bin/env bash
# ctest wrapper for cycles_area_lights_test.py: cycles_area_lights.py builds a closed room in
# Blender (the bpy venv of scripts/install-bpy.sh) lit only by a rectangle, a disk and an ellipse
# area light, renders it with Cycles and writes it as a vdb_bake JSON scene; vdb_bake bakes and
# renders that scene at its defaults and with its path tracer; the images are compared with
# Cycles'. Exit 77 (ctest SKIP_RETURN_CODE) only when install-bpy.sh recorded that bpy cannot be
# installed here.
# Usage: run_cycles_area_lights.sh VDB_BAKE WORK_DIR
set -euo pipefail
VDB_BAKE=$1
WORK=$2
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
HERE=$(dirname "$0")
rm -rf "$WORK"
mkdir -p "$WORK"
W=128 H=96 SPP=512
if ! "$BPY_PYTHON" "$HERE/cycles_area_lights.py" --out "$WORK" --width $W --height $H \
    --samples $SPP > "$WORK/cycles_area_lights.log" 2>&1; then
  tail -n 30 "$WORK/cycles_area_lights.log" >&2
  echo "FAIL: cycles_area_lights.py (log: $WORK/cycles_area_lights.log)" >&2
  exit 1
fi
grep -E "^wrote " "$WORK/cycles_area_lights.log"
"$VDB_BAKE" bake "$WORK/scene.json" -o "$WORK/bake.vdb"
"$VDB_BAKE" render "$WORK/scene.json" --cache "$WORK/bake.vdb" --width $W --height $H \
  -o "$WORK/vdb_bake.exr"
# The path tracer at 256 spp: ~1 % noise per region at this size, far inside the 10 %.
"$VDB_BAKE" render "$WORK/scene.json" --mode path --spp 256 --width $W --height $H \
  -o "$WORK/vdb_bake_path.exr"
exec "$BPY_PYTHON" "$HERE/cycles_area_lights_test.py" "$WORK/cycles_$SPP.exr" \
  "$WORK/vdb_bake.exr" --path "$WORK/vdb_bake_path.exr"
