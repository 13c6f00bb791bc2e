#!/usr/bin/env bash
# ctest wrapper for cycles_interior_test.py (issue #29, "physically based materials": its "Done
# when" check, the test-suite-sized run of bench/cycles_interior): build_room.py builds the
# interior in Blender (the bpy venv of scripts/install-bpy.sh) as an artist would, exports it with
# Blender's glTF exporter and renders it with Cycles; vdb_bake bakes and renders the .glb at its
# defaults from the file's camera; the two images are compared. Exit 77 (ctest SKIP_RETURN_CODE)
# only when install-bpy.sh recorded that bpy cannot be installed here.
# Usage: run_cycles_interior.sh VDB_BAKE WORK_DIR
set -euo pipefail
VDB_BAKE=$1
WORK=$2
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
HERE=$(dirname "$0")
BENCH=$HERE/../../bench/cycles_interior
rm -rf "$WORK"
mkdir -p "$WORK"
# A quarter of the benchmark's 256 x 192 pixels and a quarter of its 2048-spp reference's samples:
# about 1/16 of its 778 s, ~50 s of Cycles on a 2-core machine. Seed 0 (build_room.py's default).
W=128 H=96 SPP=512
if ! "$BPY_PYTHON" "$BENCH/build_room.py" --out "$WORK" --width $W --height $H --samples $SPP \
    > "$WORK/build_room.log" 2>&1; then
  tail -n 30 "$WORK/build_room.log" >&2
  echo "FAIL: build_room.py (log: $WORK/build_room.log)" >&2
  exit 1
fi
grep -E "^wrote " "$WORK/build_room.log"
# vdb_bake at its defaults (what the issue measures); only the image size, to match Cycles', and
# the glb's camera (build_room.CAMERA_NAME) are given, as bench/cycles_interior/run.sh does.
"$VDB_BAKE" bake "$WORK/room.glb" -o "$WORK/room_bake.vdb"
"$VDB_BAKE" render "$WORK/room.glb" --cache "$WORK/room_bake.vdb" --camera RoomCamera \
  --width $W --height $H -o "$WORK/vdb_bake.exr"
exec "$BPY_PYTHON" "$HERE/cycles_interior_test.py" "$WORK/cycles_$SPP.exr" "$WORK/vdb_bake.exr"
