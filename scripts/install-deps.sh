#!/usr/bin/env bash
# Installs everything saddle needs to build and test on Debian 12 (bookworm). gcc: FindHDF5
# checks libhdf5 with a C program.
# Usage: scripts/install-deps.sh [--bench]   (--bench adds VTK for the peer benchmarks and
# matplotlib for bench/plot_ns_per_triangle.py)
set -euo pipefail
packages=(
  cmake ninja-build g++ pkg-config
  libtbb-dev libfmt-dev libcli11-dev nlohmann-json3-dev zlib1g-dev libpugixml-dev libnifti2-dev
  libcgal-dev
  gcc libtiff-dev libhdf5-dev libgdcm-dev
  libgtest-dev libbenchmark-dev
  libopenmpi-dev openmpi-bin
  python3-dev python3-numpy pybind11-dev python3-pytest python3-skimage python3-scipy
  python3-setuptools python3-wheel python3-pip python3-venv python3-vtk9
)
if [[ "${1:-}" == "--bench" ]]; then packages+=(libvtk9-dev python3-matplotlib); fi
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${packages[@]}"
