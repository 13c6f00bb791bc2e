#!/usr/bin/env bash
# Installs Blender as a Python module (PyPI `bpy`) into a venv, for the test that imports a
# vdb_bake .vdb into Blender (tests/integration/blender_import.py). Called by
# scripts/install-deps.sh; idempotent (a stamp file records the installed version, so a second
# run does nothing). The wheels (bpy ~350 MB and its few dependencies) are kept in a wheelhouse
# beside the venv, so a reinstall (a new bpy version, a deleted venv) needs no download.
#
#   VDB_BAKE_BPY_VENV     venv directory (default ~/.cache/vdb_bake/bpy-venv)
#   VDB_BAKE_WHEELS       wheelhouse (default ~/.cache/vdb_bake/wheels)
#   VDB_BAKE_BPY_VERSION  bpy version (default below; bpy 4.5 LTS wheels are for CPython 3.11)
#   VDB_BAKE_SKIP_BPY=1   do nothing (the Blender test then fails and says how to install)
#
# When pip cannot install the package (no wheel for this platform, no network), the reason is
# written to $VENV.unavailable and the script exits 0: the Blender test then skips, quoting it.
set -euo pipefail
cd "$(dirname "$0")/.."
BPY_VERSION=${VDB_BAKE_BPY_VERSION:-4.5.15}
VENV=${VDB_BAKE_BPY_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/bpy-venv}
WHEELS=${VDB_BAKE_WHEELS:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/wheels}
STAMP="$VENV/.vdb_bake-bpy-$BPY_VERSION"
UNAVAILABLE="$VENV.unavailable"
# bpy's wheel is built for CPython 3.11; Debian 12's python3 is 3.11.
PYTHON=${VDB_BAKE_BPY_PYTHON:-/usr/bin/python3}

if [ "${VDB_BAKE_SKIP_BPY:-0}" = "1" ]; then
  echo "install-bpy: skipped (VDB_BAKE_SKIP_BPY=1)"
  exit 0
fi
if [ -f "$STAMP" ] && [ -x "$VENV/bin/python" ]; then
  echo "install-bpy: bpy $BPY_VERSION present in $VENV"
  exit 0
fi

# Shared libraries bpy links against (X11, GL/EGL, xkbcommon, SM) and the venv module. Blender
# runs headless in the test (factory settings, no window), but the libraries must load.
PACKAGES=(python3-venv libx11-6 libxext6 libxrender1 libxxf86vm1 libxfixes3 libxi6 libxkbcommon0
  libsm6 libice6 libgl1 libegl1 libglx0 libopengl0 libwayland-client0 libwayland-cursor0
  libwayland-egl1 libdbus-1-3)
missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "install-bpy: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

mkdir -p "$(dirname "$VENV")"
rm -f "$UNAVAILABLE"
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
mkdir -p "$WHEELS"
log="$VENV/pip-install.log"
pip=("$VENV/bin/python" -m pip --disable-pip-version-check)
echo "install-bpy: bpy==$BPY_VERSION into $VENV (wheels kept in $WHEELS)"
if ! "${pip[@]}" install -q --no-index --find-links "$WHEELS" "bpy==$BPY_VERSION" >"$log" 2>&1; then
  if ! { "${pip[@]}" download -q -d "$WHEELS" "bpy==$BPY_VERSION" &&
         "${pip[@]}" install -q --no-index --find-links "$WHEELS" "bpy==$BPY_VERSION"; } >>"$log" 2>&1; then
    reason=$(grep -E "ERROR" "$log" | tail -1)
    echo "pip install bpy==$BPY_VERSION failed with $("$PYTHON" --version 2>&1): ${reason:-see $log}" >"$UNAVAILABLE"
    echo "install-bpy: $(cat "$UNAVAILABLE")" >&2
    exit 0
  fi
fi
# The import must work (shared libraries present), not only the install.
if ! "$VENV/bin/python" -c "import bpy; print('install-bpy: Blender', bpy.app.version_string)" >>"$log" 2>&1; then
  echo "install-bpy: bpy installed but 'import bpy' fails; see $log" >&2
  tail -5 "$log" >&2
  exit 1
fi
tail -1 "$log"
touch "$STAMP"
