#!/usr/bin/env bash
# S and T of the nominal loop (piezotune verify --sensitivity) against the independent
# stepped-sine estimate of the same loop (scripts/independent_check/sensitivity.py: the
# numpy closed loop, its own plant, observer, controller and fit): within 0.5 dB and
# 3 degrees at 10 frequencies from 1 Hz to 1 kHz, at the reference's amplitude and at a
# tenth of it, for a sine column with its internal model (10 Hz, harmonics 3) and the step
# column. The table is tuned here for data/paper_spec.json on data/paper_model.json with
# the nominal plant only, at measurement delay 1 (the delay line in the loop).
# Usage: sensitivity_test.sh PIEZOTUNE_BINARY PYTHON_WITH_NUMPY SOURCE_DIR WORK_DIR
set -euo pipefail
bin="$1" python="$2" src="$3" work="$4"
rm -rf "$work"
mkdir -p "$work"
"$python" - "$src/data/paper_spec.json" "$work/spec.json" <<'PY'
import json, sys
spec = json.load(open(sys.argv[1]))
spec["references"] = [r for r in spec["references"] if r["name"] in ("10Hz", "step")]
spec["robustness"] = {"kind": "nominal"}
spec["measurement"]["delay"] = [1]
spec["sensitivity_sweep"] = "sweep:from=1,to=1000,points=10"
spec["algorithm"]["global_evaluations"] = 400
spec["algorithm"]["starts"] = 4
spec.pop("baseline", None)
spec["start"] = "center"
json.dump(spec, open(sys.argv[2], "w"), indent=1)
PY
model="$src/data/paper_model.json"
"$bin" tune --quiet --spec "$work/spec.json" --model "$model" --out "$work/gains.json" \
  > "$work/tune.txt"
status=0
"$bin" verify --quiet --sensitivity --json --spec "$work/spec.json" --model "$model" \
  --gains "$work/gains.json" > "$work/verify.json" || status=$?
[ "$status" -le 1 ] || { echo "verify failed ($status)"; exit 1; }
cd "$src/scripts/independent_check"
"$python" sensitivity.py --model "$model" --gains "$work/gains.json" --spec "$work/spec.json" \
  --verify "$work/verify.json" --json "$work/independent.json"
"$python" - "$work/independent.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
checked = sorted({(c["column"], len(c["rows"])) for c in r["columns"]})
assert checked == [("10Hz", 10), ("step", 10)], checked
assert len(r["columns"]) == 4, "two amplitudes per column"
for c in r["columns"]:
    assert c["delay"] == 1, c
    freqs = [x["frequency_hz"] for x in c["rows"]]
    assert abs(freqs[0] - 1) < 1e-12 and abs(freqs[-1] - 1000) < 1e-9, freqs
print("largest differences: %.2g dB, %.2g degrees (allowed 0.5 dB, 3 degrees)"
      % (r["max_difference_db"], r["max_difference_deg"]))
sys.exit(0 if r["max_difference_db"] <= 0.5 and r["max_difference_deg"] <= 3.0 else 1)
PY
