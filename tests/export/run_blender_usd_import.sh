#!/usr/bin/env bash
# ctest wrapper for blender_usd_import.py: runs it with the bpy venv of scripts/install-bpy.sh
# (exit 77 only when bpy cannot be installed here: tests/integration/bpy_venv.sh).
# Usage: run_blender_usd_import.sh WORK
set -euo pipefail
. "$(dirname "$0")/../integration/bpy_venv.sh"  # BPY_PYTHON, or exit 77 / 1
exec "$BPY_PYTHON" "$(dirname "$0")/blender_usd_import.py" "$@"
