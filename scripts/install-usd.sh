#!/usr/bin/env bash
# Installs Pixar's USD Python bindings (PyPI `usd-core`) into a venv, for the test that opens
# vdb_bake's USD stages with pxr and validates them (tests/export/usd_core_test.py; Debian 12
# packages no USD). Called by scripts/install-deps.sh; idempotent (a stamp file records the
# installed version, so a second run does nothing). The wheel (~30 MB, no dependencies) is kept
# in the wheelhouse scripts/install-bpy.sh uses, so a reinstall needs no download.
#
# The venv sees the system site-packages: the test reads the .vdb's grid names with Debian's
# pyopenvdb (python3-openvdb, built for /usr/bin/python3, which the venv is made from).
#
#   VDB_BAKE_USD_VENV     venv directory (default ~/.cache/vdb_bake/usd-venv)
#   VDB_BAKE_WHEELS       wheelhouse (default ~/.cache/vdb_bake/wheels)
#   VDB_BAKE_USD_VERSION  usd-core version (default below; its wheels are for CPython 3.11 too)
#   VDB_BAKE_SKIP_USD=1   do nothing (the usd-core test then fails and says how to install)
#
# When pip cannot install the package (no wheel for this platform, no network), the reason is
# written to $VENV.unavailable and the script exits 0: the usd-core test then skips, quoting it.
set -euo pipefail
cd "$(dirname "$0")/.."
USD_VERSION=${VDB_BAKE_USD_VERSION:-26.11}
VENV=${VDB_BAKE_USD_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/usd-venv}
WHEELS=${VDB_BAKE_WHEELS:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/wheels}
STAMP="$VENV/.vdb_bake-usd-core-$USD_VERSION"
UNAVAILABLE="$VENV.unavailable"
PYTHON=${VDB_BAKE_USD_PYTHON:-/usr/bin/python3}

if [ "${VDB_BAKE_SKIP_USD:-0}" = "1" ]; then
  echo "install-usd: skipped (VDB_BAKE_SKIP_USD=1)"
  exit 0
fi
if [ -f "$STAMP" ] && [ -x "$VENV/bin/python" ]; then
  echo "install-usd: usd-core $USD_VERSION present in $VENV"
  exit 0
fi
if ! dpkg-query -W -f='${Status}' python3-venv 2>/dev/null | grep -q "install ok installed"; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "install-usd: installing python3-venv"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends python3-venv
fi

mkdir -p "$(dirname "$VENV")"
rm -f "$UNAVAILABLE"
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv --system-site-packages "$VENV"
fi
mkdir -p "$WHEELS"
log="$VENV/pip-install.log"
pip=("$VENV/bin/python" -m pip --disable-pip-version-check)
echo "install-usd: usd-core==$USD_VERSION into $VENV (wheels kept in $WHEELS)"
if ! "${pip[@]}" install -q --no-index --find-links "$WHEELS" "usd-core==$USD_VERSION" >"$log" 2>&1; then
  if ! { "${pip[@]}" download -q --no-deps -d "$WHEELS" "usd-core==$USD_VERSION" &&
         "${pip[@]}" install -q --no-index --find-links "$WHEELS" "usd-core==$USD_VERSION"; } >>"$log" 2>&1; then
    reason=$(grep -E "ERROR" "$log" | tail -1)
    echo "pip install usd-core==$USD_VERSION failed with $("$PYTHON" --version 2>&1): ${reason:-see $log}" >"$UNAVAILABLE"
    echo "install-usd: $(cat "$UNAVAILABLE")" >&2
    exit 0
  fi
fi
# The import must work, not only the install.
if ! "$VENV/bin/python" -c "from pxr import Usd, UsdValidation; print('install-usd: USD', '.'.join(map(str, Usd.GetVersion())))" >>"$log" 2>&1; then
  echo "install-usd: usd-core installed but 'from pxr import Usd' fails; see $log" >&2
  tail -5 "$log" >&2
  exit 1
fi
tail -1 "$log"
touch "$STAMP"
