#!/usr/bin/env bash
# ctest wrapper for scene_writer_test.py (the add-on's scene writer in bpy): runs it with the bpy
# venv of scripts/install-bpy.sh. Exit 77 only when install-bpy.sh recorded that bpy cannot be
# installed here.
# Usage: run_scene_writer.sh WORK_DIR VDB_BAKE_EXECUTABLE
set -euo pipefail
. "$(dirname "$0")/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
rm -rf "$1"
mkdir -p "$1"
exec "$BPY_PYTHON" "$(dirname "$0")/scene_writer_test.py" "$@"
