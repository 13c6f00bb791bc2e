#!/usr/bin/env bash
# Blender's glTF importer and Cycles on a hand-written one-quad .glb with a lightmap on its
# second UV set (no vdb_bake in the loop; tests/export/gltf_lightmap_convention.py states the
# checks). Exit 77 only when bpy cannot be installed here.
# Usage: run_gltf_lightmap_convention.sh WORK   (VDB_BAKE_BPY_SERIES picks the Blender)
set -euo pipefail
. "$(dirname "$0")/../integration/bpy_venv.sh"
rm -rf "$1"
mkdir -p "$1"
exec "$BPY_PYTHON" "$(dirname "$0")/gltf_lightmap_convention.py" "$1"
