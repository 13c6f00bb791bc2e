#!/usr/bin/env bash
# ctest wrapper for blender_import.py: runs it with the bpy venv of scripts/install-bpy.sh.
# Exit 77 (ctest SKIP_RETURN_CODE) only when install-bpy.sh recorded that bpy cannot be
# installed on this machine; a venv that is simply missing is a failure.
# Usage: run_blender_import.sh FILE.vdb SCENE.obj COLOR_GRID
set -euo pipefail
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
exec "$BPY_PYTHON" "$(dirname "$0")/blender_import.py" "$@"
