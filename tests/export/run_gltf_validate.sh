#!/usr/bin/env bash
# Runs the Khronos glTF validator (scripts/install-gltf-validator.sh) on the .glb of
# `vdb_bake export` (make_gltf_export.sh): no error, no warning. Exit 77 only when the validator
# could not be installed here (its reason is quoted).
# Usage: run_gltf_validate.sh WORK
set -euo pipefail
DIR=${VDB_BAKE_NPM_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/npm}
if [ ! -f "$DIR/node_modules/gltf-validator/package.json" ]; then
  if [ -f "$DIR.unavailable" ]; then
    echo "SKIP: the glTF validator cannot be installed here: $(cat "$DIR.unavailable")"
    exit 77
  fi
  echo "FAIL: no gltf-validator in $DIR; run scripts/install-gltf-validator.sh" \
       "(scripts/install-deps.sh calls it)" >&2
  exit 1
fi
NODE_PATH="$DIR/node_modules" exec node "$(dirname "$0")/gltf_validate.js" "$1/lit.glb"
