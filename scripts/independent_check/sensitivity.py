"""The sensitivity S and complementary sensitivity T of a gain-table column's nominal loop,
by stepped sines through the independent closed loop (closed_loop.py), for comparison with
`piezotune verify --sensitivity` (docs/robust-tuning.md "Sensitivity").

usage: /usr/bin/python3 sensitivity.py --model MODEL.json --gains GAINS.json --spec SPEC.json
           --column NAME --frequencies F1,F2,... [--amplitude A] [--delay D] [--json OUT.json]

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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for flag in ("--model", "--gains", "--spec", "--column", "--frequencies"):
        ap.add_argument(flag, required=True)
    ap.add_argument("--amplitude", type=float)
    ap.add_argument("--delay", type=int)
    ap.add_argument("--json")
    args = ap.parse_args()
    nom = load_model(args.model)
    spec = load_json(args.spec)
    table = load_json(args.gains)
    Ts = float(table.get("sample_time", spec["sample_time"]))
    U = voltage_range(spec.get("saturation"), args.spec + ": saturation")
    meas = spec.get("measurement", {})
    q = float(meas.get("quantization", 0.0))
    spec_delays = meas.get("delay", 0)
    delay = args.delay if args.delay is not None else \
        int(spec_delays[0] if isinstance(spec_delays, list) else spec_delays)
    cols = [c for c in table.get("columns", []) if c.get("name") == args.column]
    if not cols:
        fail("%s: no column %r" % (args.gains, args.column))
    col = cols[0]
    v = variant_of(table, col, "%s: column %s" % (args.gains, args.column))
    g = dict(col["gains"])
    g["Ts"] = Ts
    ref, scale = zero_reference(col["reference"])
    A = scale if args.amplitude is None else args.amplitude
    freqs = [float(x) for x in args.frequencies.split(",")]
    lengths = [run_length(f, Ts) for f in freqs]
    n = max(lengths)
    t = np.arange(n) * Ts
    dist = np.column_stack([A * np.sin(2 * math.pi * f * t) for f in freqs])
    P = len(freqs)
    plants = stack([nom] * P)
    xs, _, _, _, bad = simulate(plants, np.full(P, delay), nom, g, v, ref, Ts, U, q, 0.0, 1,
                                dist=dist, n=n)
    rows = []
    print("column %s, nominal plant, delay %d, amplitude %g m, q = %g m, no noise" % (args.column, delay, A, q))
    print("%10s %10s %10s %10s %10s" % ("f [Hz]", "|S| [dB]", "S [deg]", "|T| [dB]", "T [deg]"))
    for j, f in enumerate(freqs):
        nj = lengths[j]
        ratio = fundamental(xs[:, j], f, Ts, nj) / A
        S, T = 1 + ratio, -ratio
        row = {"frequency_hz": f, "samples": nj, "diverged": bool(bad[j]),
               "s_magnitude_db": 20 * math.log10(abs(S)), "s_phase_deg": math.degrees(np.angle(S)),
               "t_magnitude_db": 20 * math.log10(abs(T)), "t_phase_deg": math.degrees(np.angle(T))}
        rows.append(row)
        print("%10.4g %10.3f %10.2f %10.3f %10.2f" % (f, row["s_magnitude_db"], row["s_phase_deg"],
                                                      row["t_magnitude_db"], row["t_phase_deg"]))
    if args.json:
        with open(args.json + ".tmp", "w") as fh:
            json.dump({"column": args.column, "delay": delay, "amplitude_m": A, "quantization": q,
                       "rows": rows}, fh, indent=1)
        os.replace(args.json + ".tmp", args.json)


if __name__ == "__main__":
    main()
