# Sourced by the ctest wrappers of the Blender tests (run_blender_*.sh, run_gltf_roundtrip.sh):
# sets BPY_PYTHON to the python of the bpy venv that scripts/install-bpy.sh made. Exits 77
# (ctest SKIP_RETURN_CODE) only when install-bpy.sh recorded that bpy cannot be installed on this
# machine; a venv that is simply missing is a failure (exit 1).
# VDB_BAKE_BPY_SERIES picks the Blender: 4.5 (default, the LTS) or 5 (`install-bpy.sh 5`).
case "${VDB_BAKE_BPY_SERIES:-4.5}" in
  4.5) VENV=${VDB_BAKE_BPY_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/bpy-venv}; _install="scripts/install-bpy.sh" ;;
  5) VENV=${VDB_BAKE_BPY5_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/bpy5-venv}; _install="scripts/install-bpy.sh 5" ;;
  *) echo "FAIL: VDB_BAKE_BPY_SERIES=$VDB_BAKE_BPY_SERIES (use 4.5 or 5)" >&2; exit 1 ;;
esac
if [ ! -x "$VENV/bin/python" ] || ! ls "$VENV"/.vdb_bake-bpy-* >/dev/null 2>&1; then
  if [ -f "$VENV.unavailable" ]; then
    echo "SKIP: Blender (bpy) cannot be installed here: $(cat "$VENV.unavailable")"
    exit 77
  fi
  echo "FAIL: no bpy venv at $VENV; run $_install (scripts/install-deps.sh calls it)" >&2
  exit 1
fi
BPY_PYTHON=$VENV/bin/python
