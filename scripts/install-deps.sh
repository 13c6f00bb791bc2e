#!/usr/bin/env bash
# Installs vdb_bake's build and test dependencies from Debian packages, Blender's bpy module
# into a venv (scripts/install-bpy.sh) and USD's Python bindings into another
# (scripts/install-usd.sh). Idempotent: when everything is installed it does
# nothing (no apt-get update, no download).
set -euo pipefail

PACKAGES=(cmake ninja-build g++ ccache libopenvdb-dev libopenvdb-tools python3-openvdb
  libembree-dev libopenimageio-dev openimageio-tools libcgal-dev libglm-dev libtbb-dev
  libgtest-dev libbenchmark-dev libboost-iostreams-dev libassimp-dev nlohmann-json3-dev
  libcli11-dev libnanoflann-dev libspdlog-dev
  libnanovdb-dev libnanovdb-tools  # export/nanovdb_*: NanoVDB headers; nanovdb_print/_validate in tests
  python3-dev pybind11-dev python3-numpy python3-pytest  # the Python module (python/) and its tests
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

# Blender as a python module for the Blender import test (a venv under ~/.cache; idempotent).
"$(dirname "$0")/install-bpy.sh"

# USD's Python bindings (usd-core) for the USD export test (a venv under ~/.cache; idempotent).
"$(dirname "$0")/install-usd.sh"
