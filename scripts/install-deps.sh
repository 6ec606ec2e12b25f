#!/usr/bin/env bash
# Installs quadmotion's build and test dependencies from Debian packages.
# Idempotent: does nothing (and prints nothing) when every package is present.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config ninja-build
  libeigen3-dev libsqlite3-dev sqlite3 libcli11-dev nlohmann-json3-dev libfmt-dev libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev libtbb-dev
  libnanoflann-dev libflann-dev liblz4-dev libfaiss-dev libhnswlib-dev
  libceres-dev libopencv-dev libopencv-contrib-dev
  clang libclang-rt-14-dev clang-format
  gnuplot-nox ccache
  python3-dev python3-pybind11 python3-numpy python3-pytest python3-pandas python3-tables python3-h5py
  python3-matplotlib python3-dask python3-distributed python3-psutil python3-setuptools python3-wheel
  libhdf5-dev
  libcpp-httplib-dev nodejs chromium
)

# `quadmotion serve`'s viewer is bundled with npm (web/package-lock.json). Debian's nodejs
# needs Debian's npm beside it; a nodejs that brings its own npm (NodeSource) conflicts with it.
if ! command -v npm >/dev/null 2>&1; then PACKAGES+=(npm); fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
