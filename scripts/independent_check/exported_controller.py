"""Independent harness for the exported C controller (`piezotune export --format c`).

usage: /usr/bin/python3 exported_controller.py --binary build/apps/piezotune [--cc cc]
           [--model data/paper_model.json] [--gains tests/report/data/paper_spec_tuned.json]
           [--column 10Hz] [--work DIR]

Exports the column's controller as C, compiles it into a shared library and drives it
through its API (PREFIX_init, PREFIX_step_at) against this checker's own exact plant
(common.py: the matrix exponential of the linear part, the closed-form Bouc-Wen jump),
written from docs/design.md without piezotune's code. The sensor is ideal (y = x), as in
`piezotune simulate` without noise or quantisation. Prints the steady-state max error
and the peak command of both, and exits 1 unless they agree to 1e-9 (relative).
"""
import argparse
import ctypes
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

from common import Reference, bw_jump, load_model, plant_zoh

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", required=True)
    ap.add_argument("--cc", default="cc")
    ap.add_argument("--model", default=str(ROOT / "data" / "paper_model.json"))
    ap.add_argument("--gains", default=str(ROOT / "tests" / "report" / "data" / "paper_spec_tuned.json"))
    ap.add_argument("--column", default="10Hz")
    ap.add_argument("--work", help="folder for the exported code (default: a temporary one)")
    args = ap.parse_args()
    work = pathlib.Path(args.work or tempfile.mkdtemp(prefix="exported_controller."))
    work.mkdir(parents=True, exist_ok=True)

    # piezotune's own run of the column, for the comparison.
    sim = json.loads(subprocess.run([args.binary, "simulate", "--model", args.model, "--gains", args.gains,
                                     "--column", args.column, "--quiet"], check=True, capture_output=True,
                                    text=True).stdout)
    subprocess.run([args.binary, "export", "--format", "c", "--prefix", "ind", "--gains", args.gains,
                    "--model", args.model, "--out", str(work / "ind.c")], check=True, capture_output=True)
    subprocess.run([args.cc, "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC", str(work / "ind.c"),
                    "-o", str(work / "libind.so"), "-lm"], check=True)
    lib = ctypes.CDLL(str(work / "libind.so"))
    lib.ind_column_index.argtypes = [ctypes.c_char_p]
    lib.ind_init.argtypes = [ctypes.c_void_p, ctypes.c_int]
    for name in ("ind_sample_time", "ind_u_max", "ind_compensated_delay"):
        getattr(lib, name).argtypes = [ctypes.c_int]
        getattr(lib, name).restype = ctypes.c_double
    lib.ind_step_at.argtypes = [ctypes.c_void_p] + [ctypes.c_double] * 6
    lib.ind_step_at.restype = ctypes.c_double
    column = lib.ind_column_index(args.column.encode())
    if column < 0:
        sys.exit("error: no column %s in %s" % (args.column, args.gains))
    state = ctypes.create_string_buffer(lib.ind_state_size())
    lib.ind_init(state, column)
    Ts, U, d_c = lib.ind_sample_time(column), lib.ind_u_max(column), lib.ind_compensated_delay(column)

    p = load_model(args.model)
    table = json.load(open(args.gains))
    ref = Reference(next(c for c in table["columns"] if c["name"] == args.column)["reference"])
    n = int(round(sim["duration_s"] / Ts))
    E = plant_zoh(np.array([p["a"]]), np.array([p["b"]]), Ts)[0]
    z = np.zeros(2)  # (x, sqrt(a) x')
    h = v_prev = 0.0
    xs = np.zeros(n)
    vmax = 0.0
    t = np.arange(n) * Ts
    xd, xd1, xd2 = ref(t)
    fb, fb1, _ = ref(t - d_c * Ts) if d_c > 0 else (xd, xd1, None)
    for k in range(n):
        xs[k] = z[0]
        v = lib.ind_step_at(state, z[0], xd[k], xd1[k], xd2[k], fb[k], fb1[k])
        vmax = max(vmax, abs(v))
        h = float(bw_jump(np.array([h]), np.array([v - v_prev]), p["A"], p["B"], p["C"])[0])
        F = p["dp"] * v - h
        z = E[:, :2] @ z + E[:, 2] * F
        v_prev = v
    w = ref.window(n, Ts)
    ours = 100.0 * np.max(np.abs(xs[-w:] - xd[-w:])) / ref.scale
    theirs = sim["result"]["metrics"]["max_error_percent"]
    applied = sim["result"]["metrics"]["max_abs_u_applied_V"]
    agree = abs(ours - theirs) / abs(theirs)
    agree_v = abs(vmax - applied) / abs(applied)
    print("exported C controller %s (column %s of %s) on the independent exact plant, %d samples:"
          % (work / "ind.c", args.column, args.gains, n))
    print("  steady-state max error %.9g %%  (piezotune simulate %.9g %%, relative difference %.2e)"
          % (ours, theirs, agree))
    print("  max |v| %.9g V  (piezotune simulate %.9g V, relative difference %.2e), U = %g V"
          % (vmax, applied, agree_v, U))
    sys.exit(0 if agree <= 1e-9 and agree_v <= 1e-9 and math.isfinite(ours) else 1)


if __name__ == "__main__":
    main()
