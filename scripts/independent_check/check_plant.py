"""Closed-form check of the exact ZOH plant propagation: constant-voltage step,
hysteresis off (A = 0), against the analytic second-order step response.

usage: /usr/bin/python3 check_plant.py
"""
import numpy as np

from common import bw_jump, plant_zoh

a, b, dp, U = 4.4209e-9, 3.7378e-6, 6.8e-6, 10.0
B, C = 0.2556, 0.0411
for Ts in (2e-4, 1e-5):
    n = int(round(0.02 / Ts))
    for volts in (5.0, 10.0):
        E = plant_zoh(np.array([a, 1.3 * a]), np.array([b, 0.7 * b]), Ts)  # two plants in one batch
        aa, bb = np.array([a, 1.3 * a]), np.array([b, 0.7 * b])
        x = np.zeros(2); z2 = np.zeros(2); h = np.zeros(2); vprev = np.zeros(2)
        xs = np.zeros((n, 2)); vs = np.zeros((n, 2))
        for k in range(n):
            xs[k] = x
            vs[k] = z2 / np.sqrt(aa)
            v = np.full(2, volts)
            h = bw_jump(h, v - vprev, 0.0, B, C)  # A = 0: h stays 0
            F = dp * v - h
            x, z2 = (E[:, 0, 0] * x + E[:, 0, 1] * z2 + E[:, 0, 2] * F,
                     E[:, 1, 0] * x + E[:, 1, 1] * z2 + E[:, 1, 2] * F)
            vprev = v
        t = np.arange(n)[:, None] * Ts
        wn = 1 / np.sqrt(aa); zeta = bb / (2 * np.sqrt(aa)); wd = wn * np.sqrt(1 - zeta ** 2)
        env = np.exp(-zeta * wn * t)
        xa = dp * volts * (1 - env * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * t)))
        va = dp * volts * env * wn / np.sqrt(1 - zeta ** 2) * np.sin(wd * t)
        ex = np.max(np.abs(xs - xa), axis=0) / (dp * volts)
        ev = np.max(np.abs(vs - va), axis=0) / np.max(np.abs(va), axis=0)
        print("Ts=%g, %g V, %d samples: max |x - x_analytic| / (dp*v) = %.2e (nominal), %.2e (a*1.3, b*0.7);"
              " velocity rel. err %.2e, %.2e" % (Ts, volts, n, ex[0], ex[1], ev[0], ev[1]))
