#!/usr/bin/env bash
# ctest wrapper for blender_voxel_offset.py: writes a one-voxel VDB with Debian's pyopenvdb
# (system python) and measures where Blender (the bpy venv of scripts/install-bpy.sh) draws it.
# Usage: run_blender_voxel_offset.sh WORK_DIR
set -euo pipefail
VENV=${VDB_BAKE_BPY_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/bpy-venv}
if [ ! -x "$VENV/bin/python" ]; then
  echo "FAIL: no bpy venv at $VENV; run scripts/install-bpy.sh" >&2
  exit 1
fi
mkdir -p "$1"
/usr/bin/python3 - "$1/one_voxel.vdb" <<'PY'
import sys
import pyopenvdb as vdb
g = vdb.FloatGrid()
g.name = "density"
g.transform = vdb.createLinearTransform(voxelSize=1.0)
g.getAccessor().setValueOn((0, 0, 0), 10.0)
vdb.write(sys.argv[1], grids=[g])
PY
exec "$VENV/bin/python" "$(dirname "$0")/blender_voxel_offset.py" "$1/one_voxel.vdb"
