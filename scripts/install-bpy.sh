#!/usr/bin/env bash
# Installs Blender as a Python module (PyPI `bpy`) into a venv, for the Blender tests (the import
# test, the add-on test, ...). Called by scripts/install-deps.sh, once per Blender series:
#
#   scripts/install-bpy.sh       Blender 4.5 LTS, the default of every Blender test
#   scripts/install-bpy.sh 5     Blender 5.x, the newest bpy wheels (the add-on test's second run)
#
# Idempotent: a stamp file in the venv records the installed version, so a second run does
# nothing. The wheels (bpy ~400 MB and its few dependencies) are kept in one wheelhouse beside the
# venvs, so a reinstall (a new bpy version, a deleted venv) needs no download.
#
#   4.5 LTS: VDB_BAKE_BPY_VENV (default ~/.cache/vdb_bake/bpy-venv), VDB_BAKE_BPY_VERSION
#            (default below), VDB_BAKE_BPY_PYTHON (default /usr/bin/python3: bpy 4.5 wheels are
#            for CPython 3.11, Debian 12's)
#   5.x:     VDB_BAKE_BPY5_VENV (default ~/.cache/vdb_bake/bpy5-venv), VDB_BAKE_BPY5_VERSION
#            (default below), VDB_BAKE_BPY5_PYTHON (default: a CPython 3.13 found on PATH or in
#            pyenv's versions; bpy 5.1 and later have wheels for CPython 3.13 only, which Debian
#            12 does not package and PyPI does not serve)
#   VDB_BAKE_WHEELS       wheelhouse (default ~/.cache/vdb_bake/wheels)
#   VDB_BAKE_SKIP_BPY=1   do nothing (the Blender tests then fail and say how to install)
#
# When bpy cannot be installed (no CPython it has wheels for, no wheel for this platform, no
# network), the reason is written to $VENV.unavailable and the script exits 0: the Blender tests
# of that series then skip, quoting it.
set -euo pipefail
cd "$(dirname "$0")/.."
SERIES=${1:-4.5}
CACHE=${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake
WHEELS=${VDB_BAKE_WHEELS:-$CACHE/wheels}

# The newest CPython 3.13 of this machine: python3.13 on PATH, else the newest pyenv 3.13.x.
find_python313() {
  local p
  for p in "$(command -v python3.13 || true)" \
           $(ls -d "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.13.*/bin/python3.13 2>/dev/null | sort -rV); do
    if [ -n "$p" ] && "$p" -c 'import sys, venv, ssl; assert sys.version_info[:2] == (3, 13)' 2>/dev/null; then
      echo "$p"
      return
    fi
  done
}

case "$SERIES" in
  4.5)
    BPY_VERSION=${VDB_BAKE_BPY_VERSION:-4.5.15}
    VENV=${VDB_BAKE_BPY_VENV:-$CACHE/bpy-venv}
    PYTHON=${VDB_BAKE_BPY_PYTHON:-/usr/bin/python3}
    ;;
  5)
    # 5.3.1 is the newest bpy on PyPI; its wheels are cp313 only (5.0.x was the last for 3.11).
    BPY_VERSION=${VDB_BAKE_BPY5_VERSION:-5.3.1}
    VENV=${VDB_BAKE_BPY5_VENV:-$CACHE/bpy5-venv}
    PYTHON=${VDB_BAKE_BPY5_PYTHON:-$(find_python313)}
    ;;
  *)
    echo "install-bpy: unknown Blender series '$SERIES' (use 4.5 or 5)" >&2
    exit 2
    ;;
esac
STAMP="$VENV/.vdb_bake-bpy-$BPY_VERSION"
UNAVAILABLE="$VENV.unavailable"

if [ "${VDB_BAKE_SKIP_BPY:-0}" = "1" ]; then
  echo "install-bpy: skipped (VDB_BAKE_SKIP_BPY=1)"
  exit 0
fi
if [ -f "$STAMP" ] && [ -x "$VENV/bin/python" ]; then
  echo "install-bpy: bpy $BPY_VERSION present in $VENV"
  exit 0
fi
mkdir -p "$(dirname "$VENV")"
if [ -z "$PYTHON" ]; then
  echo "bpy $BPY_VERSION needs CPython 3.13, and none was found (python3.13 on PATH, pyenv's" \
       "versions/3.13.*; Debian 12 has 3.11): set VDB_BAKE_BPY5_PYTHON" >"$UNAVAILABLE"
  echo "install-bpy: $(cat "$UNAVAILABLE")" >&2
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

rm -f "$UNAVAILABLE"
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
mkdir -p "$WHEELS"
log="$VENV/pip-install.log"
pip=("$VENV/bin/python" -m pip --disable-pip-version-check)
echo "install-bpy: bpy==$BPY_VERSION into $VENV ($("$PYTHON" --version 2>&1); wheels kept in $WHEELS)"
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
