#!/usr/bin/env bash
# The ASan+UBSan build, shared by the sanitizer run and the fuzzers: clang,
# everything instrumented for libFuzzer as well (fuzzer-no-link), so one build serves
# `scripts/sanitize.sh address` (the whole test suite) and `scripts/fuzz.sh`.
# -O1 with line tables only: reports name file and line; assertions stay on.
# Usage: bash scripts/asan_build.sh [TARGET...]   (default: everything)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh sanitizers
CC=clang CXX=clang++ cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=None \
  "-DCMAKE_CXX_FLAGS=-O1 -g1" "-DCMAKE_C_FLAGS=-O1 -g1" \
  -DPIEZOTUNE_SANITIZE=fuzzer -DPIEZOTUNE_BUILD_FUZZERS=ON -DPIEZOTUNE_BUILD_TESTS=ON \
  -DPIEZOTUNE_WITH_MPI=OFF > /dev/null
# (Without MPI: OpenMPI's own allocations at MPI_Init read as leaks; tests/cluster/mpi_test.sh
# runs in the release build of scripts/test.sh.)
if [ "$#" -gt 0 ]; then
  cmake --build build-asan -j "$(nproc)" --target "$@"
else
  cmake --build build-asan -j "$(nproc)"
fi
