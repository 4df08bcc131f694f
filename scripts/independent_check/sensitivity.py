"""The sensitivity S and complementary sensitivity T of a gain-table column's nominal loop,
by stepped sines through the independent closed loop (closed_loop.py), for comparison with
`piezotune verify --sensitivity` (docs/robust-tuning.md "Sensitivity").

usage: /usr/bin/python3 sensitivity.py --model MODEL.json --gains GAINS.json --spec SPEC.json
           (--verify VERIFY.json | --column NAME --frequencies F1,F2,... [--amplitude A]
           [--delay D]) [--json OUT.json]

--verify: for every column, amplitude and frequency of `piezotune verify --sensitivity
--json` (VERIFY.json), the nominal run (the plant and delay it names) here, and the largest
differences of |S|, |T| [dB] and their phases [deg] from piezotune's.

The loop: the column's gains and variant on the nominal plant, at measurement delay D (default
the spec's first), the spec's quantiser, no noise, the reference held at zero (a sine
reference at amplitude 0, so that its internal model keeps its period; a step at height 0).
A sine d = A sin(2 pi f t) is added to the deflection the sensor reads (x + d). Each run lasts
max(0.5 s, 16 periods); the fundamental of x is fitted by least squares (sin, cos, 1) over the
whole periods of d in the run's last quarter (at least two). X1 / D1 from it gives
S = 1 + X1 / D1 and T = -X1 / D1. A defaults to the column reference's amplitude.
All frequencies run as one batch (one column of the batch each, each over its own length:
the loop is causal, so the first samples of a longer run are those of a shorter one).
"""
import argparse
import json
import math
import os

import numpy as np

from closed_loop import simulate, variant_of
from common import Reference, fail, load_json, load_model, stack, voltage_range


def zero_reference(text):
    ref = Reference(text)
    if ref.kind == "sine":
        return Reference("sine:amplitude=0,frequency=%r" % ref.freq), ref.scale
    return Reference("step:height=0"), ref.scale


def run_length(f, Ts):
    return int(round(max(0.5, 16.0 / f) / Ts))


def fundamental(x, f, Ts, n):
    """X1 (complex, of a sin(w t) basis: x ~ Re/Im = sin/cos coefficients) over the window."""
    periods = max(2.0, math.floor(0.25 * n * Ts * f))
    w = int(round(periods / (f * Ts)))
    t = np.arange(n - w, n) * Ts
    basis = np.column_stack([np.sin(2 * math.pi * f * t), np.cos(2 * math.pi * f * t), np.ones(w)])
    c, *_ = np.linalg.lstsq(basis, x[n - w:n], rcond=None)
    return complex(c[0], c[1])


def estimate(nom, spec, table, column, freqs, amps, delay):
    """S at every (amplitude, frequency) of the column's nominal loop: {amplitude: [S per f]}."""
    Ts = float(table.get("sample_time", spec["sample_time"]))
    U = voltage_range(spec.get("saturation"), "spec: saturation")
    q = float(spec.get("measurement", {}).get("quantization", 0.0))
    cols = [c for c in table.get("columns", []) if c.get("name") == column]
    if not cols:
        fail("gain table: no column %r" % column)
    col = cols[0]
    v = variant_of(table, col, "gain table: column %s" % column)
    g = dict(col["gains"])
    g["Ts"] = Ts
    ref, scale = zero_reference(col["reference"])
    amps = [scale if a is None else a for a in amps]
    runs = [(a, f) for a in amps for f in freqs]
    lengths = [run_length(f, Ts) for _, f in runs]
    n = max(lengths)
    t = np.arange(n) * Ts
    dist = np.column_stack([a * np.sin(2 * math.pi * f * t) for a, f in runs])
    P = len(runs)
    xs, _, _, _, bad = simulate(stack([nom] * P), np.full(P, delay), nom, g, v, ref, Ts, U, q, 0.0, 1,
                                dist=dist, n=n)
    out = {a: [] for a in amps}
    for j, (a, f) in enumerate(runs):
        S = math.nan if bad[j] else 1 + fundamental(xs[:, j], f, Ts, lengths[j]) / a
        out[a].append(S)
    return out


def row(f, S):
    T = 1 - S
    return {"frequency_hz": f, "s_magnitude_db": 20 * math.log10(abs(S)),
            "s_phase_deg": math.degrees(np.angle(S)), "t_magnitude_db": 20 * math.log10(abs(T)),
            "t_phase_deg": math.degrees(np.angle(T))}


def wrap(d):
    return (d + 180.0) % 360.0 - 180.0


def against(args, nom, spec, table):
    """Every column and amplitude of `verify --sensitivity --json`, its nominal run here."""
    verify = load_json(args.verify)
    report = {"verify": args.verify, "columns": []}
    worst = {"dB": 0.0, "deg": 0.0}
    for column, sens in verify.get("sensitivity", {}).items():
        curves = sens["curves"]
        label = curves[0]["nominal_run"]
        if not label.startswith("nominal, delay "):
            fail("%s: %s's first run is %r, not the nominal plant" % (args.verify, column, label))
        delay = int(label.rsplit(" ", 1)[1])
        freqs = curves[0]["frequency_hz"]
        mine = estimate(nom, spec, table, column, freqs, [c["amplitude_m"] for c in curves], delay)
        for c in curves:
            rows = [row(f, S) for f, S in zip(freqs, mine[c["amplitude_m"]])]
            diff = {"dB": max(abs(c["nominal"][k][i] - r[k]) for i, r in enumerate(rows)
                              for k in ("s_magnitude_db", "t_magnitude_db")),
                    "deg": max(abs(wrap(c["nominal"][k][i] - r[k])) for i, r in enumerate(rows)
                               for k in ("s_phase_deg", "t_phase_deg"))}
            peak = max(r["s_magnitude_db"] for r in rows)
            for u in worst:
                worst[u] = max(worst[u], diff[u])
            report["columns"].append({"column": column, "amplitude_m": c["amplitude_m"], "delay": delay,
                                      "nominal_peak_db": peak, "max_difference_db": diff["dB"],
                                      "max_difference_deg": diff["deg"], "rows": rows})
            print("%-6s %8.3g um  nominal peak |S| %7.3f dB (piezotune %7.3f dB); largest differences "
                  "%.2g dB, %.2g deg over %d frequencies"
                  % (column, c["amplitude_m"] * 1e6, peak, max(c["nominal"]["s_magnitude_db"]),
                     diff["dB"], diff["deg"], len(freqs)))
    report["max_difference_db"], report["max_difference_deg"] = worst["dB"], worst["deg"]
    return report


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for flag in ("--model", "--gains", "--spec"):
        ap.add_argument(flag, required=True)
    ap.add_argument("--verify", help="verify --sensitivity --json output: check every column of it")
    ap.add_argument("--column")
    ap.add_argument("--frequencies")
    ap.add_argument("--amplitude", type=float)
    ap.add_argument("--delay", type=int)
    ap.add_argument("--json")
    args = ap.parse_args()
    nom = load_model(args.model)
    spec = load_json(args.spec)
    table = load_json(args.gains)
    if args.verify:
        report = against(args, nom, spec, table)
    else:
        if not (args.column and args.frequencies):
            fail("--column and --frequencies (or --verify)")
        delays = spec.get("measurement", {}).get("delay", 0)
        delay = args.delay if args.delay is not None else int(delays[0] if isinstance(delays, list) else delays)
        freqs = [float(x) for x in args.frequencies.split(",")]
        (amp, S), = estimate(nom, spec, table, args.column, freqs, [args.amplitude], delay).items()
        rows = [row(f, x) for f, x in zip(freqs, S)]
        print("column %s, nominal plant, delay %d, amplitude %g m, no noise" % (args.column, delay, amp))
        print("%10s %10s %10s %10s %10s" % ("f [Hz]", "|S| [dB]", "S [deg]", "|T| [dB]", "T [deg]"))
        for r in rows:
            print("%10.4g %10.3f %10.2f %10.3f %10.2f" % (r["frequency_hz"], r["s_magnitude_db"],
                                                          r["s_phase_deg"], r["t_magnitude_db"], r["t_phase_deg"]))
        report = {"column": args.column, "delay": delay, "amplitude_m": amp, "rows": rows}
    if args.json:
        with open(args.json + ".tmp", "w") as fh:
            json.dump(report, fh, indent=1)
        os.replace(args.json + ".tmp", args.json)


if __name__ == "__main__":
    main()
