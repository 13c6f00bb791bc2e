#!/usr/bin/env bash
# ctest wrapper for blender_addon_test.py: runs it with the bpy venv of scripts/install-bpy.sh.
# Exit 77 (ctest SKIP_RETURN_CODE) only when install-bpy.sh recorded that bpy cannot be
# installed on this machine; a venv that is simply missing is a failure.
# Blender's user scripts (where the add-on is installed) go to WORK_DIR, not ~/.config.
# Usage: run_blender_addon.sh WORK_DIR VDB_BAKE_EXECUTABLE
set -euo pipefail
VENV=${VDB_BAKE_BPY_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/bpy-venv}
if [ ! -x "$VENV/bin/python" ] || ! ls "$VENV"/.vdb_bake-bpy-* >/dev/null 2>&1; then
  if [ -f "$VENV.unavailable" ]; then
    echo "SKIP: Blender (bpy) cannot be installed here: $(cat "$VENV.unavailable")"
    exit 77
  fi
  echo "FAIL: no bpy venv at $VENV; run scripts/install-bpy.sh (scripts/install-deps.sh calls it)" >&2
  exit 1
fi
rm -rf "$1"
mkdir -p "$1/user_scripts"
export BLENDER_USER_SCRIPTS="$1/user_scripts"
exec "$VENV/bin/python" "$(dirname "$0")/blender_addon_test.py" "$@"
