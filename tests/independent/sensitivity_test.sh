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
"$python" - "$work" "$model" <<'PY'
import json, subprocess, sys
work, model = sys.argv[1], sys.argv[2]
verify = json.load(open(work + "/verify.json"))
failures, compared, largest = [], 0, {"dB": 0.0, "deg": 0.0}
for column in ("10Hz", "step"):
    for curve in verify["sensitivity"][column]["curves"]:
        assert curve["nominal_run"] == "nominal, delay 1", curve["nominal_run"]
        freqs = curve["frequency_hz"]
        out = "%s/independent_%s_%g.json" % (work, column, curve["amplitude_m"])
        subprocess.run([sys.executable, "sensitivity.py", "--model", model, "--gains",
                        work + "/gains.json", "--spec", work + "/spec.json", "--column", column,
                        "--amplitude", repr(curve["amplitude_m"]), "--frequencies",
                        ",".join(repr(f) for f in freqs), "--json", out],
                       check=True, stdout=subprocess.DEVNULL)
        rows = json.load(open(out))["rows"]
        mine = curve["nominal"]
        for i, row in enumerate(rows):
            assert row["frequency_hz"] == freqs[i]
            for key, tol in (("s_magnitude_db", 0.5), ("t_magnitude_db", 0.5),
                             ("s_phase_deg", 3.0), ("t_phase_deg", 3.0)):
                a, b = mine[key][i], row[key]
                d = a - b
                if key.endswith("deg"):
                    d = (d + 180.0) % 360.0 - 180.0
                compared += 1
                unit = "deg" if key.endswith("deg") else "dB"
                largest[unit] = max(largest[unit], abs(d))
                status = "ok" if abs(d) <= tol else "FAIL"
                print("%-5s %8.3g um %9.4g Hz %-15s piezotune %9.3f independent %9.3f  diff %7.3f  %s"
                      % (column, curve["amplitude_m"] * 1e6, freqs[i], key, a, b, d, status))
                if abs(d) > tol:
                    failures.append("%s %g Hz %s: %.3f vs %.3f" % (column, freqs[i], key, a, b))
print("%d comparisons, %d outside 0.5 dB / 3 degrees; largest differences %.2g dB, %.2g degrees"
      % (compared, len(failures), largest["dB"], largest["deg"]))
sys.exit(1 if failures else 0)
PY
