#!/usr/bin/env bash
# Installs the dependencies, builds piezotune (warnings as errors) and runs every test.
# Usage: bash scripts/test.sh            (build folder: build/)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
build_dir="${PIEZOTUNE_BUILD_DIR:-build}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPIEZOTUNE_WARNINGS_AS_ERRORS=ON \
      -DPIEZOTUNE_BUILD_TESTS=ON
cmake --build "$build_dir" -j "$(nproc)"
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)"
