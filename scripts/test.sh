#!/usr/bin/env bash
# Installs the dependencies, builds piezotune (warnings as errors) and runs every test.
# Usage: bash scripts/test.sh            (build folder: build/; PIEZOTUNE_NO_SKIPS=1: skips fail)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
build_dir="${PIEZOTUNE_BUILD_DIR:-build}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPIEZOTUNE_WARNINGS_AS_ERRORS=ON \
      -DPIEZOTUNE_BUILD_TESTS=ON -DPIEZOTUNE_WITH_MPI=ON -DPIEZOTUNE_BUILD_PYTHON=ON
cmake --build "$build_dir" -j "$(nproc)"
# PIEZOTUNE_NO_SKIPS=1 (set by .ci/run): a skipped test is an error, so a test that
# skips for a missing tool or file (gnuplot, chromium, bundled data) cannot pass CI silently.
log="$build_dir/ctest.log"
status=0
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)" 2>&1 | tee "$log" || status=$?
if [ "$status" -ne 0 ]; then exit "$status"; fi
if [ "${PIEZOTUNE_NO_SKIPS:-0}" = 1 ] && grep -q "(Skipped)" "$log"; then
  echo "test.sh: tests were skipped, an error with PIEZOTUNE_NO_SKIPS=1:" >&2
  grep "(Skipped)" "$log" >&2
  exit 1
fi
