#!/usr/bin/env bash
# Sanitizer runs: the whole test suite under ASan+UBSan (clang, the build that
# the fuzzers share: scripts/asan_build.sh), and the batch-runner and tuning tests under
# TSan. Usage: bash scripts/sanitize.sh [address|thread|all]
set -euo pipefail
cd "$(dirname "$0")/.."
which="${1:-all}"
jobs="$(nproc)"
if [ "$which" = address ] || [ "$which" = all ]; then
  bash scripts/asan_build.sh
  # Every test but the headline (label `headline`: a full `tune` of the paper spec, a
  # numeric pin that the release build of scripts/test.sh runs, and independent_unipolar, a
  # tune checked by the numpy closed loop; minutes under ASan) and the
  # package test (label `package`: installing and configuring, no code of ours to check).
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan --output-on-failure -j "$jobs" -LE "headline|package"
fi
if [ "$which" = thread ] || [ "$which" = all ]; then
  # -O1 with line tables only, as the ASan build (scripts/asan_build.sh).
  cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=None "-DCMAKE_CXX_FLAGS=-O1 -g1" \
    -DPIEZOTUNE_SANITIZE=thread -DPIEZOTUNE_WITH_MPI=OFF > /dev/null
  # Only what runs threads: the batch runner (core_test) and the tuner (tuning_test),
  # the tests of theirs that run batches on several threads, and the lockstep searches.
  cmake --build build-tsan -j "$jobs" --target core_test tuning_test
  regex="Batch|OneAndTwoThreads|ColumnObjective|StopRequest|FeasibleGains|Lockstep|SearchTest"
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
    ctest --test-dir build-tsan --output-on-failure -j "$jobs" -R "$regex"
fi
