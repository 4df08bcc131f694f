"""The exact frequency response of a model's linear part, written out from its parameters.

The continuous transfer function (dp + sum k_i/(tau_i s + 1)) / (a s^2 + b s + 1) and its
zero-order hold at Ts from the partial fractions, sum (r_i/p_i)(exp(p_i Ts) - 1)/(z - exp(p_i Ts)).
`p` is a model's "parameters" object (a, b, dp, creep: [{tau, k}]). Used, with CREEP_MODEL, by
test_ss_export.py and by tests/io/export_ss_octave.py (the exported MATLAB script in Octave).
"""
import numpy as np

# The paper's plant with two creep elements and an input delay of 4 record samples at 10 kHz.
CREEP_MODEL = {"schema": "piezotune.model", "version": 1,
               "parameters": {"a": 4.4209e-9, "b": 3.7378e-6, "dp": 6.8e-6, "A": 3.08e-6, "B": 0.2556,
                              "C": 0.0411, "U": 10.0,
                              "creep": [{"tau": 0.5, "k": 3e-7}, {"tau": 0.02, "k": 1e-7}]},
               "input_delay": {"samples": 4, "sample_time": 1e-4}}


def continuous_response(p, s):
    force = p["dp"] + sum(c["k"] / (c["tau"] * s + 1) for c in p["creep"])
    return force / (p["a"] * s * s + p["b"] * s + 1)


def discrete_response(p, ts, z):
    """The zero-order hold of continuous_response at ts, by its partial fractions."""
    root = np.sqrt(complex(p["b"] ** 2 - 4 * p["a"]))
    poles = [(-p["b"] + root) / (2 * p["a"]), (-p["b"] - root) / (2 * p["a"])]
    poles += [-1 / c["tau"] for c in p["creep"]]
    lead = p["a"] * np.prod([c["tau"] for c in p["creep"]])
    total = 0
    for i, pole in enumerate(poles):
        force = p["dp"] * np.prod([c["tau"] * pole + 1 for c in p["creep"]])
        for j, c in enumerate(p["creep"]):
            force += c["k"] * np.prod([d["tau"] * pole + 1 for m, d in enumerate(p["creep"]) if m != j])
        residue = force / (lead * np.prod([pole - q for k, q in enumerate(poles) if k != i]))
        e = np.exp(pole * ts)
        total = total + residue / pole * (e - 1) / (z - e)
    return total
