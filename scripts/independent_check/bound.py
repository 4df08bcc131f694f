"""Feasibility bound (docs/design.md "Delay, amplifier range, feasibility"): peak |u| of the exact continuous inverse.

usage: /usr/bin/python3 bound.py [--model MODEL.json] [--percent 10] [--U 10]
                                 [--Ts 2e-4] [--rk4-check]
Defaults: the paper's parameters, +-10 % box on (a, b, dp, A, B, C), U = 10 V.
"""
import argparse

import numpy as np

from common import PARAMS, Reference, bw_jump, bw_rk4, corners, feasibility_bound, load_model, stack

PAPER = dict(a=4.4209e-9, b=3.7378e-6, dp=6.8e-6, A=3.08e-6, B=0.2556, C=0.0411)
REFS = ["sine:amplitude=5e-05,frequency=1", "sine:amplitude=5e-05,frequency=10",
        "sine:amplitude=5e-05,frequency=30", "step:height=5e-05,duration=0.1"]


def rk4_check(nominal, named, Ts):
    rng = np.random.default_rng(0)
    # (i) single jumps from random states, closed form vs RK4 in v
    m = 20000
    A, B, C = nominal["A"], nominal["B"], nominal["C"]
    hmax = A / (B + C)
    h0 = rng.uniform(-hmax, hmax, m)
    dv = rng.uniform(-20, 20, m) * rng.choice([1, 1e-2, 1e-4], m)
    d = np.abs(bw_jump(h0, dv, A, B, C) - bw_rk4(h0, dv, A, B, C, 2000))
    print("closed form vs RK4 (2000 sub-steps), %d random jumps: max |dh| = %.3g m "
          "(%.2g of A/(B+C))" % (m, d.max(), d.max() / hmax))
    # (ii) the bound itself, both integrators, 30 Hz sine over 3 periods
    P = stack([nominal, named])
    ref = Reference("sine:amplitude=5e-05,frequency=30")
    n = int(round(3 / (30 * Ts)))
    bc = feasibility_bound(P, ref, Ts, "closed", n=n)
    br = feasibility_bound(P, ref, Ts, "rk4", nsub=200, n=n)
    print("bound over periods 2-3 of the 30 Hz sine, closed vs RK4(200): "
          "nominal %.6f / %.6f V, corner %.6f / %.6f V" % (bc[0], br[0], bc[1], br[1]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model")
    ap.add_argument("--percent", type=float, default=10.0)
    ap.add_argument("--U", type=float, default=10.0)
    ap.add_argument("--Ts", type=float, default=2e-4)
    ap.add_argument("--rk4-check", action="store_true")
    args = ap.parse_args()
    nominal = load_model(args.model) if args.model else dict(PAPER)
    cs = corners(nominal, args.percent, list(PARAMS))
    labels = ["nominal"] + [c[0] for c in cs]
    P = stack([nominal] + [c[1] for c in cs])
    bounds = np.array([feasibility_bound(P, Reference(r), args.Ts) for r in REFS])  # (4, 65)
    print("feasibility bound [V]; columns: " + " | ".join(REFS))
    print("%-32s %s" % ("nominal", " ".join("%8.4f" % x for x in bounds[:, 0])))
    named = "a+ b+ dp- A+ B- C+"
    for nm in ("a+ b+ dp- A+ B- C+", "a- b- dp- A+ B- C+", "a+ b+ dp- A+ B- C-"):
        i = labels.index(nm)
        print("%-32s %s" % (nm, " ".join("%8.4f" % x for x in bounds[:, i])))
    worst = bounds.max(axis=0)
    over = [i for i in range(1, len(labels)) if worst[i] > args.U]
    print("\ncorners whose bound exceeds %g V (any reference): %d of %d" % (args.U, len(over), len(cs)))
    for i in sorted(over, key=lambda i: -worst[i]):
        print("  %-30s %s" % (labels[i], " ".join("%8.4f" % x for x in bounds[:, i])))
    for j, r in enumerate(REFS):
        print("  %-40s %d corners > U, max %.4f V at %s" % (
            r, int(np.sum(bounds[j, 1:] > args.U)), bounds[j].max(), labels[int(np.argmax(bounds[j]))]))
    if args.rk4_check:
        print()
        rk4_check(nominal, cs[labels.index(named) - 1][1], args.Ts)


if __name__ == "__main__":
    main()
