#!/usr/bin/env bash
# Do two builds of piezotune write the same outputs? For a refactor, which must change no
# number. Runs identify (joint, held-out records) and validate, then for each bundled spec
# tune, verify --json and every export, with each binary, and compares the files byte for
# byte; only timing fields and the help text's path and ranges are left out.
# Usage: bash scripts/same_outputs.sh OLD_BINARY NEW_BINARY   (a few minutes each)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
data="$repo/data"
old_bin="$(realpath "$1")"
new_bin="$(realpath "$2")"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
outputs() {
  local bin=$1 out=$2
  mkdir -p "$out" && cd "$out"
  "$bin" identify --data "$data/step_5V_100kHz.csv" --data "$data/sine_10V_0.1Hz.csv" \
    --data "$data/sine_10V_1Hz.csv" --validate "$data/heldout_sine_7V_0.5Hz.csv" \
    --validate "$data/heldout_chirp_5V_10Hz-1kHz.csv" --structure joint --out model.json > identify.txt 2>&1
  "$bin" validate --model model.json --data "$data/heldout_sine_7V_0.5Hz.csv" > validate.json 2>&1 || true
  for s in paper_spec paper_spec_known_delay paper_spec_simulation paper_spec_unipolar; do
    local m="$data/paper_model.json"
    [ "$s" = paper_spec ] && m=model.json
    "$bin" tune --model "$m" --spec "$data/$s.json" --out "$s.gains.json" > "$s.tune.txt" 2>&1 || true
    "$bin" verify --model "$m" --gains "$s.gains.json" --spec "$data/$s.json" --json > "$s.verify.json" 2>&1 || true
    for f in c-header matlab csv json; do "$bin" export --gains "$s.gains.json" --format $f --out "$s.$f" > /dev/null; done
    "$bin" export --gains "$s.gains.json" --model "$m" --format c --out "$s.controller.c" > /dev/null
  done
  rm -f ./*.checkpoint.jsonl
}
(outputs "$old_bin" "$work/old")
(outputs "$new_bin" "$work/new")
untimed() {
  sed -E 's/[0-9.]+ s, [0-9.]+ M samples\/s//; s/"seconds": [0-9.e+-]+//; /^tune: |elapsed|solver time/d' "$1"
}
differ=0
for f in $(cd "$work/old" && ls); do
  if [[ $f == *.txt || $f == *.verify.json ]]; then
    diff -q <(untimed "$work/old/$f") <(untimed "$work/new/$f") > /dev/null || { echo "differs: $f"; differ=1; }
  else
    cmp -s "$work/old/$f" "$work/new/$f" || { echo "differs: $f"; differ=1; }
  fi
done
[ $differ = 0 ] && echo "same_outputs: all $(ls "$work/old" | wc -l) files identical"
exit $differ
