#!/usr/bin/env bash
# The main job on the bundled data: install, build, then simulate the seed paper's
# model with its published Table 2 gains and print the metrics.
# Usage: bash scripts/run.sh [output folder, default out/]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
build_dir="${PIEZOTUNE_BUILD_DIR:-build}"
out="${1:-out}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$build_dir" -j "$(nproc)" --target piezotune
mkdir -p "$out"
bin="$build_dir/apps/piezotune"
for column in 1Hz 10Hz 30Hz; do
  echo "== Table 2, column $column (paper variant, Ts = 0.2 ms, euler N = 20)"
  "$bin" simulate --model data/paper_model.json --gains data/paper_table2.json --column "$column" \
    --trace "$out/trace_table2_$column.csv" > "$out/metrics_table2_$column.json"
done
echo "Metrics and traces are in $out/"
