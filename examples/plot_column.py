"""Plots a tuned gain-table column: the reference and the deflection, the tracking error, the
voltage, and the worst steady-state error over a +-10 % box of plants (piezotune.batch).

usage: PYTHONPATH=build/python /usr/bin/python3 examples/plot_column.py \
           [--model out/model.json] [--gains out/gains.json] [--column 10Hz] [--out column.png]

Without python3-matplotlib (Debian), the numbers are printed and the plot is skipped.
"""
import argparse
import pathlib

import numpy as np

import piezotune as pt

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=str(ROOT / "bench" / "data" / "identified_model.json"))
    ap.add_argument("--gains", default=str(ROOT / "bench" / "data" / "gains_10hz.json"))
    ap.add_argument("--column", default="10Hz")
    ap.add_argument("--out", default="column.png")
    args = ap.parse_args()

    model = pt.Model.read(args.model)
    gains = pt.GainTable.read(args.gains)
    trace, result = pt.simulate(model, gains, args.column)
    m = result["metrics"]
    print("%s on %s: steady-state max error %.3g %% (RMS %.3g %%), max |u_cmd| %.3g V%s" %
          (args.column, model.name, m["max_error_percent"], m["rms_error_percent"], m["max_abs_u_cmd_V"],
           ", DIVERGED" if result["diverged"] else ""))

    # The worst case over 256 plants drawn in the +-10 % box, with 0 and 1 sample of delay.
    rng = np.random.default_rng(1)
    n = 256
    p = model.parameters
    plants = {k: p[k] * (1 + rng.uniform(-0.1, 0.1, n)) for k in ("a", "b", "dp", "A", "B", "C")}
    runs = pt.batch(model, gains, args.column, plants=plants, delays=np.arange(n) % 2)
    worst = np.nanmax(np.where(runs["diverged"], np.inf, runs["max_error_percent"]))
    print("over %d plants of the +-10 %% box (delays 0, 1): worst max error %.3g %%, median %.3g %%" %
          (n, worst, np.nanmedian(runs["max_error_percent"])))

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not found (apt-get install python3-matplotlib): plot skipped")
        return
    t_ms = 1e3 * trace["t"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), constrained_layout=True)
    ax[0].plot(t_ms, 1e6 * trace["xd"], label="reference xd")
    ax[0].plot(t_ms, 1e6 * trace["x"], label="deflection x", lw=0.8)
    ax[0].set_ylabel("um")
    ax[0].legend(loc="upper right")
    ax[1].plot(t_ms, 1e6 * (trace["x"] - trace["xd"]))
    ax[1].set_ylabel("x - xd [um]")
    ax[2].plot(t_ms, trace["u_applied"])
    ax[2].axhline(gains.u_max, color="k", lw=0.5)
    ax[2].axhline(gains.u_min, color="k", lw=0.5)
    ax[2].set_ylabel("u [V]")
    ax[2].set_xlabel("t [ms]")
    ax[3].hist(runs["max_error_percent"][~runs["diverged"]], bins=32)
    ax[3].set_xlabel("steady-state max error over the box [%]")
    fig.suptitle("%s, column %s" % (pathlib.Path(args.gains).name, args.column))
    fig.savefig(args.out, dpi=120)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
