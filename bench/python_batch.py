"""The Python module's batch against a vectorised numpy loop of the same equations.

usage: /usr/bin/python3 bench/python_batch.py [--build build] [--plants 1024] [--repeats 3]
           [--model bench/data/identified_model.json] [--gains bench/data/gains_10hz.json]
           [--column 10Hz]

Both run one closed-loop column (by default the tuned 10 Hz column: Lyapunov law, reference
nominal term, hysteresis feedforward, implicit observer, aligned delay compensation) on the
same plants, drawn uniformly in the +-10 % box of a, b, dp, A, B, C around the model, without
sensor noise and quantisation so that both see the same measurements. The numpy loop is the
independent checker's (scripts/independent_check/closed_loop.py, written from docs/design.md
alone), vectorised over plants: one numpy operation per equation per sample. piezotune.batch
is timed on one thread and on all cores; the numpy loop runs on one (numpy's elementwise
operations do not thread). Prints the closed-loop samples per second of each, their ratio,
and how far the two implementations' steady-state errors differ (they must agree; a ratio
between programs that compute different things would mean nothing).
"""
import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--plants", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--model", default=str(ROOT / "bench" / "data" / "identified_model.json"))
    ap.add_argument("--gains", default=str(ROOT / "bench" / "data" / "gains_10hz.json"))
    ap.add_argument("--column", default="10Hz")
    args = ap.parse_args()
    sys.path.insert(0, str(pathlib.Path(args.build) / "python"))
    sys.path.insert(0, str(ROOT / "scripts" / "independent_check"))
    import piezotune as pt
    import closed_loop as reference_loop
    from common import PARAMS, Reference, load_json, load_model, voltage_range

    model = pt.Model.read(args.model)
    gains = pt.GainTable.read(args.gains)
    table = load_json(args.gains)
    column = next(c for c in table["columns"] if c["name"] == args.column)
    variant = reference_loop.variant_of(table, column, args.gains)
    g = dict(column["gains"], Ts=float(table["sample_time"]))
    Ts, U = float(table["sample_time"]), voltage_range(table["saturation"], args.gains + ": saturation")
    ref = Reference(column["reference"])
    nominal = load_model(args.model)

    rng = np.random.default_rng(1)
    P = args.plants
    plants = {k: nominal[k] * (1.0 + rng.uniform(-0.1, 0.1, P)) for k in PARAMS}
    delays = np.zeros(P, dtype=int)
    samples = P * ref.n_samples(Ts)

    def run_piezotune(threads):
        return pt.batch(model, gains, args.column, plants=plants, delays=delays, duration=ref.duration,
                        quantization=0.0, noise_std=0.0, threads=threads)

    def run_numpy():
        xs, umax, ulo, uhi, bad = reference_loop.simulate(plants, delays, nominal, g, variant, ref, Ts, U, 0.0, 0.0, 1)
        return reference_loop.metrics(xs, umax, ulo, uhi, U, bad, ref, Ts)

    def best(f):
        times, out = [], None
        for _ in range(args.repeats):
            start = time.perf_counter()
            out = f()
            times.append(time.perf_counter() - start)
        return min(times), out

    t1, ours = best(lambda: run_piezotune(1))
    tn, ours_n = best(lambda: run_piezotune(0))
    tnp, theirs = best(run_numpy)
    assert int(ours["samples"].sum()) == samples, "the two loops ran different lengths"
    for name in ours:
        np.testing.assert_array_equal(ours[name], ours_n[name])  # threads do not change results
    a, b = ours["max_error_percent"], theirs["max_err_pct"]
    agree = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))
    umax = float(np.max(np.abs(ours["max_abs_u_cmd_V"] - theirs["max_abs_u"]) / theirs["max_abs_u"]))

    def rate(t):
        return samples / t / 1e6

    print("python_batch: %d plants x %d samples (%s, column %s, %s), best of %d" %
          (P, ref.n_samples(Ts), os.path.basename(args.gains), args.column, column["reference"], args.repeats))
    print("  piezotune.batch, 1 thread : %8.3f s  %7.2f M samples/s" % (t1, rate(t1)))
    print("  piezotune.batch, %d cores  : %8.3f s  %7.2f M samples/s" % (os.cpu_count(), tn, rate(tn)))
    print("  numpy loop (1 core)       : %8.3f s  %7.2f M samples/s" % (tnp, rate(tnp)))
    print("  ratio numpy / piezotune   : %.1fx on one core, %.1fx on all cores" % (tnp / t1, tnp / tn))
    print("  agreement: max relative difference of the steady-state max error %.2e, of max |u_cmd| %.2e"
          % (agree, umax))
    print(json.dumps({"plants": P, "samples": samples, "piezotune_1_thread_s": t1, "piezotune_all_cores_s": tn,
                      "numpy_s": tnp, "ratio_one_core": tnp / t1, "ratio_all_cores": tnp / tn,
                      "max_error_relative_difference": agree}))


if __name__ == "__main__":
    main()
