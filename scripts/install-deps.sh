#!/usr/bin/env bash
# Installs vdb_bake's build and test dependencies from Debian packages, Blender's bpy module
# into a venv (scripts/install-bpy.sh) and USD's Python bindings into another
# (scripts/install-usd.sh), and the Khronos glTF validator from npm
# (scripts/install-gltf-validator.sh). Idempotent: when everything is installed it does
# nothing (no apt-get update, no download).
set -euo pipefail

PACKAGES=(cmake ninja-build g++ ccache libopenvdb-dev libopenvdb-tools python3-openvdb
  libembree-dev libopenimageio-dev openimageio-tools libcgal-dev libglm-dev libtbb-dev
  libgtest-dev libbenchmark-dev libboost-iostreams-dev libassimp-dev nlohmann-json3-dev
  libcli11-dev libnanoflann-dev libspdlog-dev
  libnanovdb-dev libnanovdb-tools  # export/nanovdb_*: NanoVDB headers; nanovdb_print/_validate in tests
  python3-dev pybind11-dev python3-numpy python3-pytest  # the Python module (python/) and its tests
  python3-pip python3-venv  # `pip install .` (pyproject.toml) and its test, python.wheel
  clang libclang-rt-14-dev  # clang + libFuzzer runtime for scripts/fuzz.sh
  clang-format  # layout.clang_format: src/ formatted as .clang-format says
  curl xz-utils patch  # scripts/tsan-tbb.sh fetches and patches Debian's oneTBB source
  # A single-node Slurm cluster for the farm test (scripts/slurm/local-cluster.sh): controller,
  # node daemon, sbatch/squeue/scontrol and munge; the slurm-wlm metapackage adds nothing else.
  slurmctld slurmd slurm-client munge)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
else
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The build backend of `pip install .` (pyproject.toml), which Debian 12 does not package: its
# wheels (scikit-build-core, packaging, pathspec) kept in the wheelhouse of install-bpy.sh, so
# the test python.wheel installs from there without network. When they cannot be downloaded, the
# reason is recorded and that test skips, quoting it.
CACHE=${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake
WHEELS=${VDB_BAKE_WHEELS:-$CACHE/wheels}
SKBUILD=scikit-build-core==${VDB_BAKE_SKBUILD_VERSION:-1.2.1}
SKBUILD_STAMP="$WHEELS/.vdb_bake-${SKBUILD/==/-}"  # written once the wheel and its dependencies are there
mkdir -p "$WHEELS" "$CACHE"
if [ -f "$SKBUILD_STAMP" ]; then
  echo "install-deps: $SKBUILD present in $WHEELS"
elif log=$(/usr/bin/python3 -m pip --disable-pip-version-check download -q -d "$WHEELS" "$SKBUILD" 2>&1); then
  echo "install-deps: $SKBUILD downloaded into $WHEELS"
  rm -f "$CACHE/scikit-build-core.unavailable"
  touch "$SKBUILD_STAMP"
else
  echo "pip download $SKBUILD failed: $(grep -E ERROR <<<"$log" | tail -1)" >"$CACHE/scikit-build-core.unavailable"
  echo "install-deps: $(cat "$CACHE/scikit-build-core.unavailable")" >&2
fi

# Blender as a python module for the Blender tests (venvs under ~/.cache; idempotent): 4.5 LTS,
# which every Blender test uses, and 5.x, on which the add-on test runs too.
"$(dirname "$0")/install-bpy.sh" 4.5
"$(dirname "$0")/install-bpy.sh" 5

# USD's Python bindings (usd-core) for the USD export test (a venv under ~/.cache; idempotent).
"$(dirname "$0")/install-usd.sh"

# The Khronos glTF validator (npm) for the glTF export test (under ~/.cache; idempotent).
"$(dirname "$0")/install-gltf-validator.sh"
