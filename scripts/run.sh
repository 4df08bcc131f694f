#!/usr/bin/env bash
# The main job on the bundled data: install, build, then
#   identify the actuator from the bundled records (Ceres, joint grey-box fit),
#   tune the observer and controller gains for the paper's experimental spec (NLopt
#   against the TBB batch simulator), export the gain table for a real-time target,
#   verify it against the spec and write an HTML report.
# Usage: bash scripts/run.sh [output folder, default out/]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
build_dir="${PIEZOTUNE_BUILD_DIR:-build}"
out="${1:-out}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPIEZOTUNE_BUILD_PYTHON=ON > /dev/null
# The command line, and the Python module (PYTHONPATH=build/python python3 -c "import piezotune").
cmake --build "$build_dir" -j "$(nproc)" --target piezotune piezotune_python
mkdir -p "$out"
bin="$build_dir/apps/piezotune"
records=(--data data/step_5V_100kHz.csv --data data/sine_10V_0.1Hz.csv --data data/sine_10V_1Hz.csv)
heldout=(--validate data/heldout_sine_7V_0.5Hz.csv --validate data/heldout_chirp_5V_10Hz-1kHz.csv)

echo "== 1/5 identify: joint fit of a, b, dp, A, B, C on the bundled records"
"$bin" identify "${records[@]}" "${heldout[@]}" --structure joint --out "$out/model.json"

echo "== 2/5 tune: data/paper_spec.json (worst case over the robust set, |u| <= U)"
"$bin" tune --model "$out/model.json" --spec data/paper_spec.json --out "$out/gains.json" --time

echo "== 3/5 export: the controller as C for the real-time target, and a MATLAB script"
"$bin" export --gains "$out/gains.json" --model "$out/model.json" --format c --out "$out/controller.c"
"$bin" export --gains "$out/gains.json" --format matlab --out "$out/gains.m"

echo "== 4/5 verify: the tuned table against the spec"
# A requirement the table misses is a result, not an error of the job: the job goes on to
# the report and says so at the end (PIEZOTUNE_STRICT=1 makes it exit with verify's code).
verify_status=0
"$bin" verify --model "$out/model.json" --gains "$out/gains.json" --spec data/paper_spec.json || verify_status=$?
if [ "$verify_status" -gt 1 ]; then exit "$verify_status"; fi

echo "== 5/5 report"
"$bin" report --model "$out/model.json" --gains "$out/gains.json" --spec data/paper_spec.json \
  --data data/step_5V_100kHz.csv --data data/sine_10V_1Hz.csv --data data/heldout_sine_7V_0.5Hz.csv \
  --out "$out/report.html" --quiet

echo
echo "gain table:  $out/gains.json"
echo "C controller: $out/controller.c, $out/controller.h    MATLAB: $out/gains.m"
echo "model:       $out/model.json"
echo "report:      $out/report.html"
if [ "$verify_status" -eq 1 ]; then
  echo "verify:      FAIL: the table misses a requirement of data/paper_spec.json (the rows above; README: Results)"
  if [ "${PIEZOTUNE_STRICT:-0}" = 1 ]; then exit 1; fi
else
  echo "verify:      PASS"
fi
