#!/usr/bin/env bash
# Blender's glTF importer and Cycles on the lightmap export of make_gltf_export.sh (WORK/lm):
# lit.glb, whose floor, ceiling, back and red walls and box must be lightmapped and whose other
# triangles (the left and window walls, the emissive panel) must be on COLOR_0, and colors.glb
# (--no-lightmap: all on COLOR_0), each against vdb_bake's direct view of the same bake
# (tests/export/gltf_cycles.py states the checks and tolerances). Exit 77 only when bpy cannot be
# installed here.
# Usage: run_gltf_lightmap_cycles.sh WORK
set -euo pipefail
. "$(dirname "$0")/../integration/bpy_venv.sh"
LM=$1/lm
"$BPY_PYTHON" "$(dirname "$0")/gltf_cycles.py" "$LM/lit.glb" "$LM/direct.exr" "$LM" view \
  --lightmapped floor,ceiling,wall_back,wall_right,box --source "$LM/room.glb"
exec "$BPY_PYTHON" "$(dirname "$0")/gltf_cycles.py" "$LM/colors.glb" "$LM/direct.exr" "$LM" view
