#!/usr/bin/env bash
# libFuzzer runs: builds the fuzz targets in the ASan+UBSan build
# (scripts/asan_build.sh, shared with `scripts/sanitize.sh address`) and runs each for
# SECONDS (default 30, the CI smoke; 600 for a real session) on its seed corpus.
# Findings are written to build-asan/findings/. Usage: bash scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-30}"
targets=()
for corpus in tests/fuzz/corpus/*/; do targets+=("$(basename "$corpus")_fuzzer"); done
bash scripts/asan_build.sh "${targets[@]}"
mkdir -p build-asan/findings
status=0
for corpus in tests/fuzz/corpus/*/; do
  name="$(basename "$corpus")"
  work="build-asan/corpus/$name"
  mkdir -p "$work"
  echo "fuzz: $name for ${seconds}s" >&2
  if ! "build-asan/tests/fuzz/${name}_fuzzer" -max_total_time="$seconds" -print_final_stats=1 \
       -artifact_prefix="build-asan/findings/${name}-" "$work" "$corpus" 2> "build-asan/$name.log"; then
    echo "fuzz: $name FOUND A CRASH, see build-asan/$name.log and build-asan/findings/" >&2
    tail -30 "build-asan/$name.log" >&2
    status=1
  fi
  grep -E 'stat::number_of_executed_units' "build-asan/$name.log" | sed "s/^/fuzz: $name: /" >&2 || true
done
exit $status
