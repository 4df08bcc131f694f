"""Shared pieces of the independent checker: Bouc-Wen jump, exact ZOH plant
matrices, references, file loading, the feasibility bound.

Everything is vectorised over a leading batch axis (numpy arrays of shape (P,)).
SI units throughout (m, s, V).  Written from docs/design.md sections 3-6b only.
"""
import itertools
import json
import math
import sys

import numpy as np

PARAMS = ("a", "b", "dp", "A", "B", "C")


def fail(msg):
    sys.stderr.write("error: %s\n" % msg)
    sys.exit(2)


# ---------------------------------------------------------------- Bouc-Wen
def bw_jump(h, dv, A, B, C):
    """Bouc-Wen state after a monotone input increment dv, closed form.

    Over a monotone increment, with w = |dv| and s = sign(dv):
      dh/dw = s*A - B*h - s*C*|h|, i.e. linear on each side of h = 0:
        s*h >= 0 ("with" side):    dh/dw = s*A - (B + C)*h   -> s*A/(B+C)
        s*h <  0 ("against" side): dh/dw = s*A - (B - C)*h   (reaches 0 at w*)
    Solved exactly, split at the crossing w* = ln(1 + (B-C)|h|/A)/(B-C).
    """
    s = np.sign(dv)
    w = np.abs(dv)
    k1 = B - C
    k2 = B + C
    target = s * A / k2
    with np.errstate(all="ignore"):
        h_with = target + (h - target) * np.exp(-k2 * w)
        wstar = np.log1p(np.abs(h) * k1 / A) / k1
        t1 = s * A / k1
        h_before = t1 + (h - t1) * np.exp(-k1 * w)
        h_after = -target * np.expm1(-k2 * (w - wstar))
    against = s * h < 0
    return np.where(against, np.where(w <= wstar, h_before, h_after), h_with)


def bw_rk4(h, dv, A, B, C, nsub=400):
    """Same jump, by classical RK4 in v with nsub equal sub-steps (test oracle)."""
    s = np.where(dv >= 0, 1.0, -1.0)
    dx = dv / nsub

    def f(hh):
        return A - B * s * hh - C * np.abs(hh)

    for _ in range(nsub):
        k1 = f(h)
        k2 = f(h + 0.5 * dx * k1)
        k3 = f(h + 0.5 * dx * k2)
        k4 = f(h + dx * k3)
        h = h + dx / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return h


def bw_slope(h, s, A, B, C):
    """dh/dv at state h for direction s (+1/-1)."""
    return A - B * s * h - C * np.abs(h)


# ------------------------------------------------------------ plant (ZOH)
def expm_batch(M):
    """Matrix exponential of a batch (P, n, n): scaling and squaring + Taylor(20)."""
    norm = np.max(np.sum(np.abs(M), axis=-1), axis=-1)
    j = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / 0.25))).astype(int)
    jmax = int(j.max()) if j.size else 0
    Ms = M / (2.0 ** j)[:, None, None]
    n = M.shape[-1]
    E = np.broadcast_to(np.eye(n), M.shape).copy()
    term = E.copy()
    for i in range(1, 21):
        term = term @ Ms / i
        E = E + term
    for r in range(jmax):  # square each matrix its own number of times
        sq = j > r
        E[sq] = E[sq] @ E[sq]
    return E


def plant_zoh(a, b, Ts):
    """Exact ZOH map of a x'' + b x' + x = F over Ts, F constant.

    State z = (x, sqrt(a)*x') (balanced so the Taylor series is well scaled).
    Returns E of shape (P, 2, 3): z+ = E[:, :, :2] @ z + E[:, :, 2] * F.
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    P = a.size
    r = 1.0 / np.sqrt(a)
    M = np.zeros((P, 3, 3))
    M[:, 0, 1] = r
    M[:, 1, 0] = -r
    M[:, 1, 1] = -b / a
    M[:, 1, 2] = r
    return expm_batch(M * Ts)[:, :2, :]


# ------------------------------------------------------------- references
class Reference:
    """'sine:amplitude=..,frequency=..[,offset=..]' or 'step:height=..[,duration=..]'."""

    def __init__(self, text):
        self.text = text
        kind, _, rest = text.partition(":")
        kv = {}
        for item in filter(None, rest.split(",")):
            k, eq, val = item.partition("=")
            if not eq:
                fail("reference '%s': bad item '%s'" % (text, item))
            kv[k.strip()] = float(val)
        self.kind = kind.strip()
        allowed = {"sine": {"amplitude", "frequency", "offset"},
                   "step": {"height", "duration"}}.get(self.kind)
        if allowed is None:
            fail("reference '%s': kind must be sine or step" % text)
        if set(kv) - allowed:
            fail("reference '%s': unknown keys %s" % (text, sorted(set(kv) - allowed)))
        if self.kind == "sine":
            self.amp = kv["amplitude"]
            self.freq = kv["frequency"]
            self.offset = kv.get("offset", 0.0)
            self.duration = max(1.0, 10.0 / self.freq)
        else:
            self.amp = kv["height"]
            self.duration = kv.get("duration", 1.0)
        self.scale = abs(self.amp)

    def n_samples(self, Ts):
        return int(round(self.duration / Ts))

    def window(self, n, Ts):
        """Number of final samples in the steady-state window."""
        if self.kind == "sine":
            return int(round(2.0 / (self.freq * Ts)))
        return int(round(0.2 * n))

    def __call__(self, t):
        """xd, xd', xd'' at times t (array)."""
        t = np.asarray(t, float)
        if self.kind == "sine":
            w = 2 * math.pi * self.freq
            return (self.offset + self.amp * np.sin(w * t),
                    self.amp * w * np.cos(w * t),
                    -self.amp * w * w * np.sin(w * t))
        on = (t >= 0).astype(float)
        return self.amp * on, 0.0 * t, 0.0 * t


# ------------------------------------------------------------------ files
def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        fail("%s: %s" % (path, e))


def load_model(path):
    p = load_json(path).get("parameters")
    if not isinstance(p, dict):
        fail("%s: missing 'parameters' object" % path)
    if p.get("creep"):
        fail("%s: parameters.creep is not empty; this checker has no creep" % path)
    for k in PARAMS:
        if not isinstance(p.get(k), (int, float)):
            fail("%s: parameters.%s missing or not a number" % (path, k))
    if not p["B"] > abs(p["C"]):
        fail("%s: need B > |C|" % path)
    return {k: float(p[k]) for k in PARAMS}


def corners(nominal, percent, names):
    """All 2^len(names) corners of the +-percent box: list of (label, params)."""
    out = []
    for signs in itertools.product((-1, 1), repeat=len(names)):
        p = dict(nominal)
        lab = []
        for nm, sg in zip(names, signs):
            if nm not in PARAMS:
                fail("robustness.parameters: unknown parameter '%s'" % nm)
            p[nm] = nominal[nm] * (1 + sg * percent / 100.0)
            lab.append("%s%s" % (nm, "+" if sg > 0 else "-"))
        out.append((" ".join(lab), p))
    return out


def stack(plist):
    """List of parameter dicts -> dict of arrays."""
    return {k: np.array([p[k] for p in plist], float) for k in PARAMS}


# ----------------------------------------------------- feasibility bound
def inverse_inputs(P, ref, Ts, method="closed", nsub=400, n=None):
    """Exact continuous inverse sampled at t_k: u_k with
    dp*u_k - h(u_k) = a*xd'' + b*xd' + xd, h driven along u_{k-1} -> u_k from rest.
    P: dict of arrays (batch).  Returns u, shape (n, batch).
    Safeguarded Newton (bisection fallback) on the monotone g(u) = dp*u - h(u)."""
    jump = bw_jump if method == "closed" else (lambda h, dv, A, B, C: bw_rk4(h, dv, A, B, C, nsub))
    if n is None:
        n = ref.n_samples(Ts)
    xd, xd1, xd2 = ref(np.arange(n) * Ts)
    a, b, dp, A, B, C = (P[k] for k in PARAMS)
    hb = 2 * A / (B - np.abs(C))  # generous bound on |h|
    u_prev = np.zeros_like(a)
    h_prev = np.zeros_like(a)
    out = np.empty((n, a.size))
    for k in range(n):
        T = a * xd2[k] + b * xd1[k] + xd[k]
        lo = (T - hb) / dp - 1e-3
        hi = (T + hb) / dp + 1e-3
        u = u_prev + (T - (dp * u_prev - h_prev)) / dp  # first guess
        for _ in range(100):
            u = np.where((u > lo) & (u < hi), u, 0.5 * (lo + hi))
            dv = u - u_prev
            h = jump(h_prev, dv, A, B, C)
            r = dp * u - h - T
            if np.all(np.abs(r) <= 1e-16 + 1e-11 * np.abs(T)):
                break
            lo = np.where(r < 0, u, lo)
            hi = np.where(r > 0, u, hi)
            slope = dp - bw_slope(h, np.where(dv >= 0, 1.0, -1.0), A, B, C)
            u = u - r / slope
        else:
            raise RuntimeError("inverse did not converge at sample %d" % k)
        out[k] = u
        u_prev, h_prev = u, h
    return out


def feasibility_range(P, ref, Ts, method="closed", nsub=400, n=None):
    """Lowest and highest u of the inverse, after the first period (sine) or over the run (step)."""
    u = inverse_inputs(P, ref, Ts, method, nsub, n)
    k0 = int(round(1.0 / (ref.freq * Ts))) if ref.kind == "sine" else 0
    return np.min(u[k0:], axis=0), np.max(u[k0:], axis=0)


def feasibility_bound(P, ref, Ts, method="closed", nsub=400, n=None):
    """Peak |u| of the inverse: after the first period (sine) or over the run (step)."""
    lo, hi = feasibility_range(P, ref, Ts, method, nsub, n)
    return np.maximum(-lo, hi)


def voltage_range(value, where):
    """A file's amplifier range: U (meaning [-U, U]) or [min, max]."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0:
        return -float(value), float(value)
    if (isinstance(value, list) and len(value) == 2 and all(isinstance(x, (int, float)) for x in value)
            and value[0] < value[1]):
        return float(value[0]), float(value[1])
    fail("%s: expected U > 0 or [min, max] with min < max, got %r" % (where, value))
