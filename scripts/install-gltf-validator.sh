#!/usr/bin/env bash
# Installs the Khronos glTF validator (npm package `gltf-validator`, the official validator
# compiled to JavaScript) under ~/.cache/vdb_bake/npm, for the test that validates the .glb of
# `vdb_bake export` (tests/export/gltf_validate.js). Called by scripts/install-deps.sh;
# idempotent (a stamp records the installed version). Needs Node.js and npm (installed from
# Debian when missing).
#
#   VDB_BAKE_NPM_DIR                  install prefix (default ~/.cache/vdb_bake/npm)
#   VDB_BAKE_GLTF_VALIDATOR_VERSION   version (default below)
#   VDB_BAKE_SKIP_GLTF_VALIDATOR=1    do nothing (the validator test then fails, saying how)
#
# When npm cannot install it (no network, no registry), the reason is written to
# $DIR.unavailable and the script exits 0: the validator test then skips, quoting it.
set -euo pipefail
VERSION=${VDB_BAKE_GLTF_VALIDATOR_VERSION:-2.0.0-dev.3.10}
DIR=${VDB_BAKE_NPM_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/npm}
STAMP="$DIR/.vdb_bake-gltf-validator-$VERSION"
UNAVAILABLE="$DIR.unavailable"

if [ "${VDB_BAKE_SKIP_GLTF_VALIDATOR:-0}" = "1" ]; then
  echo "install-gltf-validator: skipped (VDB_BAKE_SKIP_GLTF_VALIDATOR=1)"
  exit 0
fi
if [ -f "$STAMP" ] && [ -f "$DIR/node_modules/gltf-validator/package.json" ]; then
  echo "install-gltf-validator: gltf-validator $VERSION present in $DIR"
  exit 0
fi
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "install-gltf-validator: installing nodejs and npm"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends nodejs npm
fi
mkdir -p "$DIR"
rm -f "$UNAVAILABLE"
log="$DIR/npm-install.log"
echo "install-gltf-validator: gltf-validator@$VERSION into $DIR"
if ! (cd "$DIR" && npm install --no-audit --no-fund --prefix "$DIR" "gltf-validator@$VERSION") \
    >"$log" 2>&1; then
  reason=$(grep -E "ERR" "$log" | tail -1)
  echo "npm install gltf-validator@$VERSION failed: ${reason:-see $log}" >"$UNAVAILABLE"
  echo "install-gltf-validator: $(cat "$UNAVAILABLE")" >&2
  exit 0
fi
touch "$STAMP"
