#!/usr/bin/env bash
# ctest wrapper for cycles_spot_edge.py (a Blender spot of blend 0.3 on a plane, Cycles against
# vdb_bake from Blender's glTF export). Exit 77 only when install-bpy.sh recorded that bpy cannot
# be installed here.
# Usage: run_cycles_spot_edge.sh WORK_DIR VDB_BAKE_EXECUTABLE
set -euo pipefail
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
rm -rf "$1"
mkdir -p "$1"
exec "$BPY_PYTHON" "$(dirname "$0")/cycles_spot_edge.py" "$@"
