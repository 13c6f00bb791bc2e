#!/usr/bin/env bash
# ctest wrapper for in_blender.py: the vdb_bake module imported into Blender's python (the
# bpy venv of scripts/install-bpy.sh). Exit 77 (skip) only when install-bpy.sh recorded that bpy
# cannot be installed here; a missing venv is a failure (tests/integration/bpy_venv.sh).
# Usage: run_bpy_module.sh MODULE_DIR
set -euo pipefail
. "$(dirname "$0")/../integration/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
export PYTHONDONTWRITEBYTECODE=1
export PYTHONPATH="$1${PYTHONPATH:+:$PYTHONPATH}"
exec "$BPY_PYTHON" "$(dirname "$0")/in_blender.py"
