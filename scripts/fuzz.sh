#!/usr/bin/env bash
# libFuzzer runs (issue 6): builds the fuzz targets with clang and runs each for
# SECONDS (default 30, the CI smoke; 600 for a real session) on its seed corpus.
# Findings are written to build-fuzz/findings/. Usage: bash scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-30}"
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPIEZOTUNE_SANITIZE=fuzzer -DPIEZOTUNE_BUILD_FUZZERS=ON -DPIEZOTUNE_BUILD_TESTS=OFF > /dev/null
targets=()
for corpus in tests/fuzz/corpus/*/; do targets+=("$(basename "$corpus")_fuzzer"); done
cmake --build build-fuzz -j "$(nproc)" --target "${targets[@]}"
mkdir -p build-fuzz/findings
status=0
for corpus in tests/fuzz/corpus/*/; do
  name="$(basename "$corpus")"
  work="build-fuzz/corpus/$name"
  mkdir -p "$work"
  echo "fuzz: $name for ${seconds}s" >&2
  if ! "build-fuzz/tests/fuzz/${name}_fuzzer" -max_total_time="$seconds" -print_final_stats=1 \
       -artifact_prefix="build-fuzz/findings/${name}-" "$work" "$corpus" 2> "build-fuzz/$name.log"; then
    echo "fuzz: $name FOUND A CRASH, see build-fuzz/$name.log and build-fuzz/findings/" >&2
    tail -30 "build-fuzz/$name.log" >&2
    status=1
  fi
  grep -E 'stat::number_of_executed_units' "build-fuzz/$name.log" | sed "s/^/fuzz: $name: /" >&2 || true
done
exit $status
