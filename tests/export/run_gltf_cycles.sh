#!/usr/bin/env bash
# Blender's glTF importer and Cycles on the .glb of `vdb_bake export` (make_gltf_export.sh)
# against vdb_bake's direct view of the same bake (tests/export/gltf_cycles.py states the
# tolerances). Exit 77 only when bpy cannot be installed here.
# Usage: run_gltf_cycles.sh WORK
set -euo pipefail
. "$(dirname "$0")/../integration/bpy_venv.sh"
exec "$BPY_PYTHON" "$(dirname "$0")/gltf_cycles.py" "$1/lit.glb" "$1/direct.exr" "$1" view
