#!/usr/bin/env bash
# Installs the Debian packages piezotune builds and tests with. Idempotent:
# packages already present are left alone, and apt is only asked when one is missing.
# Usage: bash scripts/install_deps.sh [sanitizers]   (sanitizers: also clang and its
# sanitizer and libFuzzer runtimes, for scripts/asan_build.sh)
set -euo pipefail
packages=(cmake ninja-build g++ pkg-config clang-format
          libeigen3-dev libxsimd-dev libceres-dev libnlopt-cxx-dev libtbb-dev
          nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
          gnuplot-nox chromium openmpi-bin libopenmpi-dev
          pybind11-dev python3-dev python3-numpy python3-pytest
          octave octave-control)
if [ "${1:-}" = sanitizers ]; then packages+=(clang libclang-rt-14-dev); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#packages[@]} packages present" >&2
  exit 0
fi
sudo_cmd=""
[ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
echo "install_deps: installing ${missing[*]}" >&2
$sudo_cmd apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
