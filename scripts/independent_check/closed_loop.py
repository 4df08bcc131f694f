"""Independent sampled-data closed loop (docs/design.md sections 3-6b, with 5b), vectorised over plants.

usage: /usr/bin/python3 closed_loop.py --model MODEL.json --gains GAINS.json --spec SPEC.json
           [--delays 0,1] [--noise 0|1] [--json OUT.json]
           [--nominal-only] [--quantization Q] [--columns NAME,...] [--check]

--check: exit 1 unless, for every column, the worst error of its own reference
meets the spec column's max_error_percent and u_cmd stays in the spec's
required range (requirements.u_range or +-max_abs_u, default the saturation)
on every checked run, start-up included.

Checked set per reference: the nominal plant plus every corner of the spec's
+-percent box whose feasibility bound for that reference lies in the amplifier
range (the spec's saturation: U for [-U, U], or [min, max]), each at every
listed measurement delay.  For every gain-table column: its own reference and
the spec's step_test, with that column's gains and variant.

Section 5b (internal model of the period): a column whose variant has
"harmonics": H > 0 (its gains then carry harmonic_gain [1/s] and
harmonic_phase, H angles [rad]) adds the adaptive harmonic term to theta_hat
when it runs a sine reference; on the step test (no period) the term is off.
"""
import argparse
import json
import math
import os

import numpy as np

from common import (PARAMS, Reference, bw_jump, corners, fail, feasibility_range, load_json,
                    load_model, plant_zoh, stack, voltage_range)

VARIANT_DEFAULTS = {"control_law": "paper", "nominal_term": "none", "hysteresis_feedforward": False,
                    "observer_model": "paper", "discretization": "euler", "substeps": 1,
                    "delay_compensation": "none", "compensated_delay": 0, "harmonics": 0}
VARIANT_VALUES = {"control_law": ("paper", "lyapunov"), "nominal_term": ("none", "state", "reference"),
                  "observer_model": ("paper", "model_based"), "discretization": ("euler", "implicit"),
                  "delay_compensation": ("none", "aligned")}


def variant_of(table, col, where):
    v = dict(VARIANT_DEFAULTS)
    src = col.get("variant", table.get("variant"))
    if not isinstance(src, dict):
        fail("%s: no variant object" % where)
    unknown = set(src) - set(VARIANT_DEFAULTS)
    if unknown:
        fail("%s: unknown variant fields %s" % (where, sorted(unknown)))
    v.update(src)
    for k, vals in VARIANT_VALUES.items():
        if v[k] not in vals:
            fail("%s: variant.%s = %r, expected one of %s" % (where, k, v[k], vals))
    H = v["harmonics"]
    if isinstance(H, bool) or not isinstance(H, int) or not 0 <= H <= 8:
        fail("%s: variant.harmonics = %r, expected an integer 0..8 (section 5b)" % (where, H))
    if H and "variant" not in col:
        fail("%s: harmonics in the table-wide variant (section 5b: a column's own variant only)" % where)
    if H and not col.get("reference", "").strip().startswith("sine"):
        fail("%s: harmonics = %d for a reference without a period (%r)" % (where, H, col.get("reference")))
    if H:
        gains = col.get("gains", {})
        hg, ph = gains.get("harmonic_gain"), gains.get("harmonic_phase")
        if isinstance(hg, bool) or not isinstance(hg, (int, float)) or not math.isfinite(hg):
            fail("%s: gains.harmonic_gain missing or not a number (harmonics = %d)" % (where, H))
        if (not isinstance(ph, list) or len(ph) != H
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in ph)):
            fail("%s: gains.harmonic_phase must be a list of %d numbers [rad]" % (where, H))
    return v


def shown_variant(v):
    """The variant as printed and reported: harmonics only when on, so H = 0 output is unchanged."""
    return {k: x for k, x in v.items() if not (k == "harmonics" and not x)}


def observer_step(x1, x2, y, r, g, nom, v):
    """Integrate the super-twisting observer over Ts with y, r = -y + dp*v + m held."""
    a, b = nom["a"], nom["b"]
    beta, alpha = g["beta"], g["alpha"]
    N = int(v["substeps"])
    dt = g["Ts"] / N
    for _ in range(N):
        if v["discretization"] == "euler":
            e = y - x1
            se = np.sign(e)
            x1, x2 = (x1 + dt * (x2 + beta * np.sqrt(np.abs(e)) * se),
                      x2 + dt * ((r - b * x2) / a + alpha * se))
        else:  # implicit Euler of the set-valued sign, closed form
            gg = 1.0 / (1.0 + dt * b / a)
            P = gg * (x2 + dt * r / a)
            Q = gg * dt * alpha
            E0 = y - x1 - dt * P
            on = np.abs(E0) <= dt * Q
            c = np.maximum(np.abs(E0) - dt * Q, 0.0)
            s = 2 * c / (dt * beta + np.sqrt((dt * beta) ** 2 + 4 * c))  # root of s^2 + dt*beta*s = c
            with np.errstate(all="ignore"):
                sigma = np.where(on, E0 / (dt * Q), np.sign(E0))
            sigma = np.where(on & (dt * Q == 0), 0.0, sigma)
            e_plus = np.where(on, 0.0, np.sign(E0) * s * s)
            x1, x2 = y - e_plus, P + Q * sigma
    return x1, x2


def simulate(plants, delays, nom, g, v, ref, Ts, U, q, noise_std, seed, dist=None, n=None):
    """One batch closed loop.  plants: dict of arrays (P,), delays: int array (P,), U: (u_min, u_max).
    dist: None, or an output disturbance d (n, P) [m]: the sensor reads x + d (before its delay).
    n: samples (default: the reference's run length).
    Returns x samples (n, P), max |u_cmd|, min u_cmd and max u_cmd (P,) and the diverged mask."""
    n = ref.n_samples(Ts) if n is None else n
    t = np.arange(n) * Ts
    xd, xd1, xd2 = ref(t)
    if v["delay_compensation"] == "aligned":
        xdf, xd1f, _ = ref(t - float(v["compensated_delay"]) * Ts)
    else:
        xdf, xd1f = xd, xd1
    a, b, dp = nom["a"], nom["b"], nom["dp"]
    l1, l2, gam = g["lambda1"], g["lambda2"], g["gamma"]
    tmax = math.inf if g.get("theta_max") is None else float(g["theta_max"])
    E = plant_zoh(plants["a"], plants["b"], Ts)
    e00, e01, e02, e10, e11, e12 = (E[:, i, j] for i in (0, 1) for j in (0, 1, 2))
    P = delays.size
    cols = np.arange(P)
    rng = np.random.default_rng(seed)
    x = np.zeros(P); z2 = np.zeros(P); h = np.zeros(P); hh = np.zeros(P)
    vprev = np.zeros(P); x1 = np.zeros(P); x2 = np.zeros(P); th = np.zeros(P)
    xs = np.zeros((n, P)); umax = np.zeros(P); ulo = np.full(P, np.inf); uhi = np.full(P, -np.inf)
    sensed = xs if dist is None else np.zeros((n, P))  # what the sensor reads: x (+ d)
    lyap = v["control_law"] == "lyapunov"
    nterm, hff, mb = v["nominal_term"], bool(v["hysteresis_feedforward"]), v["observer_model"] == "model_based"
    # section 5b: internal model of the period, only for a sine reference (a step has no period)
    H = int(v["harmonics"]) if ref.kind == "sine" else 0
    if H:
        w = 2 * math.pi * ref.freq
        g_h = Ts * float(g["harmonic_gain"])
        h_max = dp * max(abs(U[0]), abs(U[1]))  # the model's dp, the amplifier's range
        phi = [float(x) for x in g["harmonic_phase"]]
        cp = np.array([[math.cos(ph)] for ph in phi])  # (H, 1): the same for every plant
        sp = np.array([[math.sin(ph)] for ph in phi])
        cw = np.array([[math.cos(i * w * Ts)] for i in range(1, H + 1)])
        sw = np.array([[math.sin(i * w * Ts)] for i in range(1, H + 1)])
        hp = np.zeros((H, P)); hq = np.zeros((H, P))  # p_i, q_i [m], per plant
        hc = np.ones((H, 1)); hs = np.zeros((H, 1))   # (c_i, s_i) = (cos, sin)(i w t_k), by rotation
    with np.errstate(all="ignore"):
        for k in range(n):
            xs[k] = x
            if dist is not None:
                sensed[k] = x + dist[k]
            # x_0 = 0 (and d(0) = 0 for a sine), so the reading before the delay's first is 0 too
            y = sensed[np.maximum(k - delays, 0), cols]
            if q > 0:
                y = q * np.round(y / q)
            if noise_std > 0:
                y = y + noise_std * rng.standard_normal(P)
            xi1 = y - xdf[k]
            xi2 = x2 - xd1f[k]
            s1 = np.tanh(xi1)
            z = xi2 + l1 * s1
            if lyap:
                K = l1 * (1 - s1 * s1) * xi2 + s1 + l2 * z
            else:
                K = l1 * (z + l1 * s1) + s1 + l2 * z
            nn = 0.0 if nterm == "none" else (y + b * x2 if nterm == "state" else xd[k] + b * xd1[k])
            f = hh if hff else 0.0
            if H:
                hsum = hp[0] * hc[0] + hq[0] * hs[0]
                for i in range(1, H):
                    hsum = hsum + (hp[i] * hc[i] + hq[i] * hs[i])
                theta = th + hsum
            else:
                theta = th
            u = (-theta + nn + f + a * (xd2[k] - K)) / dp
            umax = np.fmax(umax, np.abs(u))
            ulo = np.fmin(ulo, u)
            uhi = np.fmax(uhi, u)
            th = np.clip(th + Ts * gam * z, -tmax, tmax)
            if H:
                gz = g_h * z
                rc = hc * cp - hs * sp  # cos(i w t_k + phi_i)
                rs = hs * cp + hc * sp  # sin(i w t_k + phi_i)
                hp = np.clip(hp + gz * rc, -h_max, h_max)
                hq = np.clip(hq + gz * rs, -h_max, h_max)
                hc, hs = hc * cw - hs * sw, hs * cw + hc * sw  # on to t_k+1
            vk = np.clip(u, U[0], U[1])
            dv = vk - vprev
            hh = bw_jump(hh, dv, nom["A"], nom["B"], nom["C"])
            r = -y + dp * vk - (hh if mb else 0.0)
            x1, x2 = observer_step(x1, x2, y, r, g, nom, v)
            h = bw_jump(h, dv, plants["A"], plants["B"], plants["C"])
            F = plants["dp"] * vk - h
            x, z2 = e00 * x + e01 * z2 + e02 * F, e10 * x + e11 * z2 + e12 * F
            vprev = vk
    bad = ~np.all(np.isfinite(xs) & (np.abs(xs) <= 1.0), axis=0)
    umax[~np.isfinite(umax)] = np.inf
    return xs, umax, ulo, uhi, bad


def metrics(xs, umax, ulo, uhi, U, bad, ref, Ts):
    n = xs.shape[0]
    t = np.arange(n) * Ts
    xd = ref(t)[0]
    w = ref.window(n, Ts)
    err = xs[-w:] - xd[-w:, None]
    with np.errstate(all="ignore"):
        m = {"max_err_pct": 100 * np.max(np.abs(err), axis=0) / ref.scale,
             "rms_err_pct": 100 * np.sqrt(np.mean(err ** 2, axis=0)) / ref.scale,
             "max_abs_u": umax.copy(),
             # volts by which u_cmd left the range at its low and high end (<= 0: inside)
             "u_below_min": np.where(np.isfinite(ulo), U[0] - ulo, np.inf),
             "u_above_max": np.where(np.isfinite(uhi), uhi - U[1], np.inf)}
        if ref.kind == "step":
            rel = xs / ref.amp
            m["overshoot_pct"] = 100 * np.maximum(0.0, np.max(rel, axis=0) - 1)
            out = np.abs(rel - 1) > 0.02
            last = np.where(out.any(axis=0), n - 1 - np.argmax(out[::-1], axis=0), -1)
            m["settling_s"] = (last + 1) * Ts
    for key in m:
        if key not in ("max_abs_u", "u_below_min", "u_above_max"):
            m[key] = np.where(bad, np.inf, m[key])
    return m


def summarise(m, labels):
    s = {}
    for key, vals in m.items():
        i = int(np.argmax(vals))
        s[key] = {"worst": float(vals[i]), "at": labels[i]}
    return s


def fmt(x):
    return "inf" if not np.isfinite(x) else "%.4g" % x


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--gains", required=True)
    ap.add_argument("--spec", required=True)
    ap.add_argument("--delays", default="0,1")
    ap.add_argument("--noise", type=int, default=0, choices=(0, 1))
    ap.add_argument("--json")
    ap.add_argument("--nominal-only", action="store_true", help="check the nominal plant only")
    ap.add_argument("--quantization", type=float, help="override measurement.quantization")
    ap.add_argument("--columns", help="only these column names (comma list)")
    ap.add_argument("--seed", type=int, default=1, help="noise seed")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless every column meets its error target and the command range")
    args = ap.parse_args()

    nom = load_model(args.model)
    spec = load_json(args.spec)
    table = load_json(args.gains)
    Ts = float(spec["sample_time"])
    U = voltage_range(spec.get("saturation"), args.spec + ": saturation")
    if "sample_time" in table and abs(float(table["sample_time"]) - Ts) > 1e-12 * Ts:
        fail("%s: sample_time = %g differs from the spec's %g" % (args.gains, table["sample_time"], Ts))
    if "saturation" in table and voltage_range(table["saturation"], args.gains + ": saturation") != U:
        fail("%s: saturation = %r differs from the spec's %r" % (args.gains, table["saturation"], spec["saturation"]))
    meas = spec.get("measurement", {})
    q = float(meas.get("quantization", 0.0)) if args.quantization is None else args.quantization
    noise_std = float(meas.get("noise_std", 0.0)) if args.noise else 0.0
    delays = [int(d) for d in args.delays.split(",")]
    rob = spec.get("robustness", {})
    box = [] if args.nominal_only or "percent" not in rob else \
        corners(nom, float(rob["percent"]), list(rob.get("parameters", PARAMS)))
    step_ref = Reference(spec["step_test"])

    print("model %s | gains %s | spec %s" % (args.model, args.gains, args.spec))
    print("Ts = %g s, U = [%g, %g] V, q = %g m, noise_std = %g m, delays %s (spec measurement.delay = %s), "
          "%d box corners" % (Ts, U[0], U[1], q, noise_std, delays, meas.get("delay"), len(box)))

    bound_cache = {}

    def checked_set(ref):
        if ref.text not in bound_cache:
            allp = [("nominal", nom)] + box
            lo, hi = feasibility_range(stack([p for _, p in allp]), ref, Ts)
            bound_cache[ref.text] = (allp, lo, hi)
        allp, lo, hi = bound_cache[ref.text]
        b = np.maximum(-lo, hi)
        inside = (lo >= U[0]) & (hi <= U[1])
        keep = [0] + [i for i in range(1, len(allp)) if inside[i]]
        excluded = [(allp[i][0], [float(lo[i]), float(hi[i])]) for i in range(1, len(allp)) if not inside[i]]
        labels, plist, dl = [], [], []
        for d in delays:
            for i in keep:
                labels.append("%s, d=%d" % (allp[i][0], d))
                plist.append(allp[i][1])
                dl.append(d)
        return labels, stack(plist), np.array(dl), excluded, float(b[0])

    req = spec.get("requirements", {})
    if "u_range" in req:
        need = voltage_range(req["u_range"], args.spec + ": requirements.u_range")
    elif "max_abs_u" in req:
        need = voltage_range(req["max_abs_u"], args.spec + ": requirements.max_abs_u")
    else:
        need = U
    targets = {c["name"]: c.get("requirements", {}).get("max_error_percent") for c in spec.get("references", [])}
    failures = []
    report = {"model": args.model, "gains": args.gains, "spec": args.spec, "delays": delays,
              "quantization": q, "noise_std": noise_std, "columns": []}
    wanted = None if not args.columns else set(args.columns.split(","))
    for ci, col in enumerate(table.get("columns", [])):
        name = col.get("name", "column%d" % ci)
        if wanted and name not in wanted:
            continue
        where = "%s: columns[%d]" % (args.gains, ci)
        v = variant_of(table, col, where)
        g = dict(col["gains"])
        g["Ts"] = Ts
        crep = {"name": name, "reference": col["reference"], "variant": shown_variant(v), "gains": col["gains"]}
        print("\n=== column %s: %s" % (name, col["reference"]))
        print("    variant: " + ", ".join("%s=%s" % kv for kv in shown_variant(v).items()))
        for tag, ref in (("own", Reference(col["reference"])), ("step_test", step_ref)):
            labels, plants, dl, excluded, b0 = checked_set(ref)
            xs, umax, ulo, uhi, bad = simulate(plants, dl, nom, g, v, ref, Ts, U, q, noise_std, args.seed)
            m = metrics(xs, umax, ulo, uhi, U, bad, ref, Ts)
            nomi = [i for i, lab in enumerate(labels) if lab.startswith("nominal,")]
            res = {"reference": ref.text, "n_checked": len(labels), "nominal_bound_V": b0,
                   "excluded_infeasible": excluded, "diverged": [labels[i] for i in np.flatnonzero(bad)],
                   "worst": summarise(m, labels),
                   "nominal": {labels[i]: {k: float(m[k][i]) for k in m} for i in nomi}}
            crep[tag] = res
            if tag == "own" and args.check:
                worst_err = res["worst"]["max_err_pct"]
                if targets.get(name) is not None and not worst_err["worst"] <= targets[name]:
                    failures.append("%s: worst error %s %% > %g %% at %s"
                                    % (name, fmt(worst_err["worst"]), targets[name], worst_err["at"]))
                lo_i, hi_i = int(np.argmax(m["u_below_min"])), int(np.argmax(m["u_above_max"]))
                lowest, highest = float(U[0] - m["u_below_min"][lo_i]), float(m["u_above_max"][hi_i] + U[1])
                if not (lowest >= need[0] and highest <= need[1]):
                    failures.append("%s: u_cmd spans [%s, %s] V, outside the required [%g, %g] V (at %s / %s)"
                                    % (name, fmt(lowest), fmt(highest), need[0], need[1], labels[lo_i], labels[hi_i]))
            print("  [%s] %s: %d runs (%d delays), nominal bound %.3f V, %d corners excluded, %d diverged"
                  % (tag, ref.text, len(labels), len(delays), b0, len(excluded), int(bad.sum())))
            for k, s in res["worst"].items():
                print("      worst %-13s %10s   at %s" % (k, fmt(s["worst"]), s["at"]))
            for lab, mm in res["nominal"].items():
                print("      %-18s " % lab + "  ".join("%s=%s" % (k, fmt(x)) for k, x in mm.items()))
        report["columns"].append(crep)
    print("\ncorners excluded as infeasible (the inverse needs voltages outside U):")
    for r, (allp, lo, hi) in bound_cache.items():
        lst = ["%s ([%.3f, %.3f] V)" % (allp[i][0], lo[i], hi[i]) for i in range(1, len(allp))
               if lo[i] < U[0] or hi[i] > U[1]]
        print("  %s: %d: %s" % (r, len(lst), "; ".join(lst) if lst else "none"))
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            json.dump(report, f, indent=1, default=lambda o: None if o is None else str(o))
        os.replace(args.json + ".tmp", args.json)
    if args.check:
        print("\ncheck: " + ("every column meets its error target with u_cmd in [%g, %g] V" % need
                             if not failures else "FAILED"))
        for f in failures:
            print("  " + f)
        if failures:
            raise SystemExit(1)


if __name__ == "__main__":
    main()
