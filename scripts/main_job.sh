#!/usr/bin/env bash
# The main job's steps on the bundled data, with a built piezotune binary (scripts/run.sh
# builds it, then calls this; the CTest `results_tables` calls it with the test build's):
#   identify the actuator from the bundled records (Ceres, joint grey-box fit),
#   tune the observer and controller gains for the paper's experimental spec (and find its
#   table's margins) and for the same spec with the delay known (batched search against the
#   batch simulator),
#   export the gain table for a real-time target (and the model's linear part as ss), verify both tables (and the paper's own
#   Table 2 gains) against their specs, check the tuned tables and the delay margins with the
#   independent numpy closed loop, write the HTML report, and write the results tables (scripts/results.sh).
# Usage: bash scripts/main_job.sh BINARY OUT_FOLDER
# Exit 0 when it ran: a requirement a table misses is a result, not an error of the job;
# the verify status of the paper spec's table is in OUT/verify.status (0 pass, 1 fail).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$1
out=$2
mkdir -p "$out" "$out/known_delay"
records=(--data data/step_5V_100kHz.csv --data data/sine_10V_0.1Hz.csv --data data/sine_10V_1Hz.csv)
heldout=(--validate data/heldout_sine_7V_0.5Hz.csv --validate data/heldout_chirp_5V_10Hz-1kHz.csv)
python=/usr/bin/python3

# verify SPEC GAINS [--json]: exit 0 pass, 1 a requirement missed; bad input (2) ends the job.
verify() {
  local status=0
  "$bin" verify --model "$out/model.json" --gains "$2" --spec "$1" --quiet "${@:3}" || status=$?
  if [ "$status" -gt 1 ]; then exit "$status"; fi
  return "$status"
}

echo "== 1/7 identify: joint fit of a, b, dp, A, B, C on the bundled records"
"$bin" identify "${records[@]}" "${heldout[@]}" --structure joint --out "$out/model.json"

echo "== 2/7 tune: data/paper_spec.json (worst case over the robust set, |u| <= U), and the margins"
"$bin" tune --model "$out/model.json" --spec data/paper_spec.json --out "$out/gains.json" --time \
  --margins

echo "== 3/7 export: the controller as C for the real-time target, a MATLAB script, and the model as ss"
"$bin" export --gains "$out/gains.json" --model "$out/model.json" --format c --out "$out/controller.c"
"$bin" export --gains "$out/gains.json" --format matlab --out "$out/gains.m"
"$bin" export --gains "$out/gains.json" --model "$out/model.json" --format ss-matlab --out "$out/model_ss.m"
"$bin" export --gains "$out/gains.json" --model "$out/model.json" --format ss-python --out "$out/model_ss.py"

echo "== 4/7 verify: the tuned table against the spec, and the paper's Table 2 gains against it"
verify_status=0
verify data/paper_spec.json "$out/gains.json" || verify_status=$?
echo "$verify_status" > "$out/verify.status"
verify data/paper_spec.json "$out/gains.json" --json --sensitivity > "$out/verify.json" || true
verify data/paper_spec.json data/paper_table2.json --json > "$out/verify_table2.json" || true

echo "== 5/7 tune and verify: data/paper_spec_known_delay.json (the same spec, delay known)"
"$bin" tune --model "$out/model.json" --spec data/paper_spec_known_delay.json \
  --out "$out/known_delay/gains.json" --quiet
verify data/paper_spec_known_delay.json "$out/known_delay/gains.json" --json \
  > "$out/known_delay/verify.json" || true

echo "== 6/7 independent check: the numpy closed loop (scripts/independent_check/)"
"$python" scripts/independent_check/closed_loop.py --model "$out/model.json" \
  --gains "$out/gains.json" --spec data/paper_spec.json --noise 1 \
  --json "$out/independent.json" > "$out/independent.txt"
"$python" scripts/independent_check/closed_loop.py --model "$out/model.json" \
  --gains "$out/known_delay/gains.json" --spec data/paper_spec_known_delay.json --delays 1 \
  --noise 1 --json "$out/known_delay/independent.json" > "$out/known_delay/independent.txt"
"$python" scripts/independent_check/delay_margin.py --model "$out/model.json" \
  --gains "$out/gains.json" --spec data/paper_spec.json \
  --json "$out/independent_delay_margin.json" > "$out/independent_delay_margin.txt"
"$python" scripts/independent_check/sensitivity.py --model "$out/model.json" \
  --gains "$out/gains.json" --spec data/paper_spec.json --verify "$out/verify.json" \
  --json "$out/independent_sensitivity.json" > "$out/independent_sensitivity.txt"

echo "== 7/7 report and results"
"$bin" report --model "$out/model.json" --gains "$out/gains.json" --spec data/paper_spec.json \
  --data data/step_5V_100kHz.csv --data data/sine_10V_1Hz.csv --data data/heldout_sine_7V_0.5Hz.csv \
  --data data/heldout_chirp_5V_10Hz-1kHz.csv \
  --out "$out/report.html" --quiet --margins --sensitivity
bash scripts/results.sh "$out"
