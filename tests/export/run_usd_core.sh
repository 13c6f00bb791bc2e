#!/usr/bin/env bash
# ctest wrapper for usd_core_test.py: runs it with the usd-core venv of scripts/install-usd.sh.
# Exit 77 (ctest SKIP_RETURN_CODE) only when install-usd.sh recorded that usd-core cannot be
# installed on this machine; a venv that is simply missing is a failure.
# Usage: run_usd_core.sh WORK
set -euo pipefail
VENV=${VDB_BAKE_USD_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/usd-venv}
if [ ! -x "$VENV/bin/python" ] || ! ls "$VENV"/.vdb_bake-usd-core-* >/dev/null 2>&1; then
  if [ -f "$VENV.unavailable" ]; then
    echo "SKIP: USD (usd-core) cannot be installed here: $(cat "$VENV.unavailable")"
    exit 77
  fi
  echo "FAIL: no usd-core venv at $VENV; run scripts/install-usd.sh (scripts/install-deps.sh calls it)" >&2
  exit 1
fi
exec "$VENV/bin/python" "$(dirname "$0")/usd_core_test.py" "$@"
