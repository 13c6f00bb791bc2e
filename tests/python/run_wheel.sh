#!/usr/bin/env bash
# ctest `python.wheel`: `pip install .` of the source tree (pyproject.toml, scikit-build-core) into
# a fresh venv of PYTHON made in a temporary directory, then in_wheel.py in that venv, from there
# (outside the source tree): the installed files, a bake and a render of the Cornell box.
#
# No network: scikit-build-core and its dependencies come from the wheelhouse that
# scripts/install-deps.sh fills (pip --no-index); numpy from Debian (--system-site-packages). Exit
# 77 (ctest SKIP_RETURN_CODE) only when install-deps.sh recorded that scikit-build-core cannot be
# downloaded here; a wheelhouse that simply lacks it is a failure. The wheel's build directory is
# the one a developer's `pip install .` uses (build-wheel-TAG/ in the source tree, kept), so a
# rerun compiles nothing, and a first run takes its objects from ccache (scripts/build.sh's).
# Usage: run_wheel.sh SOURCE_DIR PYTHON
set -euo pipefail
source_dir=$1
python=$2
cache=${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake
wheels=${VDB_BAKE_WHEELS:-$cache/wheels}
if ! ls "$wheels"/scikit_build_core-*.whl >/dev/null 2>&1; then
  if [ -f "$cache/scikit-build-core.unavailable" ]; then
    echo "SKIP: scikit-build-core cannot be installed here: $(cat "$cache/scikit-build-core.unavailable")"
    exit 77
  fi
  echo "FAIL: no scikit-build-core wheel in $wheels; run scripts/install-deps.sh" >&2
  exit 1
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/vdb_bake_wheel.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
t0=$SECONDS
"$python" -m venv --system-site-packages "$tmp/venv"
log=$tmp/pip.log
# No PYTHONPATH: the module must come from the venv, not from a build tree.
if ! env -u PYTHONPATH "$tmp/venv/bin/python" -m pip install --disable-pip-version-check \
       --no-index --find-links "$wheels" "$source_dir" >"$log" 2>&1; then
  cat "$log" >&2
  echo "FAIL: pip install $source_dir failed (above)" >&2
  exit 1
fi
t1=$SECONDS
grep -E "^Successfully installed" "$log" || { cat "$log" >&2; echo "FAIL: pip installed nothing" >&2; exit 1; }
mkdir "$tmp/run"
cd "$tmp/run"
env -u PYTHONPATH PYTHONDONTWRITEBYTECODE=1 "$tmp/venv/bin/python" "$source_dir/tests/python/in_wheel.py" "$source_dir"
echo "wheel: venv + pip install ${t1}s, checks $((SECONDS - t1))s"
