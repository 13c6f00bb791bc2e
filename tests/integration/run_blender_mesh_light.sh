#!/usr/bin/env bash
# ctest wrapper for blender_mesh_light_test.py (issue #32 part 1: the add-on's "Bake light onto
# meshes" on the Cornell box, its Cycles frame against vdb_bake's direct render of the same bake).
# Exit 77 (ctest SKIP_RETURN_CODE) only when install-bpy.sh recorded that bpy cannot be installed
# on this machine; a venv that is simply missing is a failure. Blender's user scripts (where the
# add-on is installed) go to WORK_DIR.
# Usage: run_blender_mesh_light.sh WORK_DIR VDB_BAKE_EXECUTABLE PYTHON_MODULE_DIR [--picture PNG]
set -euo pipefail
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
rm -rf "$1"
mkdir -p "$1/user_scripts"
export BLENDER_USER_SCRIPTS="$1/user_scripts"
exec "$BPY_PYTHON" "$(dirname "$0")/blender_mesh_light_test.py" "$@"
