"""export --format ss-python | ss-matlab: the exported models reproduce the plant's frequency response.

The Python file is imported with numpy alone (python-control is not in Debian 12); the MATLAB
file's matrix literals are parsed here. Both are evaluated as C (jwI - A)^-1 B + D and
Cd (zI - Ad)^-1 Bd + Dd, z = exp(jw Ts), against the model's response written out below from
its parameters: the continuous transfer function (dp + sum k_i/(tau_i s + 1)) / (a s^2 + b s + 1)
and its zero-order hold from the partial fractions, sum (r_i/p_i)(exp(p_i Ts) - 1)/(z - exp(p_i Ts)).
"""
import json
import re
import runpy

import numpy as np
import pytest

from conftest import DATA, run_cli

# The paper's plant with two creep elements and an input delay of 4 record samples at 10 kHz.
PARAMETERS = {"a": 4.4209e-9, "b": 3.7378e-6, "dp": 6.8e-6, "A": 3.08e-6, "B": 0.2556, "C": 0.0411,
              "U": 10.0, "creep": [{"tau": 0.5, "k": 3e-7}, {"tau": 0.02, "k": 1e-7}]}
MODEL = {"schema": "piezotune.model", "version": 1, "parameters": PARAMETERS,
         "input_delay": {"samples": 4, "sample_time": 1e-4}}
TABLE = DATA / "paper_table2.json"
TS = 2e-4  # the table's
FREQUENCIES = np.logspace(0, np.log10(2000.0), 50)  # Hz
RELATIVE = 1e-9  # the bound; a 4x4 complex solve, the poles well separated


def continuous_response(s):
    p = PARAMETERS
    force = p["dp"] + sum(c["k"] / (c["tau"] * s + 1) for c in p["creep"])
    return force / (p["a"] * s * s + p["b"] * s + 1)


def discrete_response(z):
    """The zero-order hold of continuous_response at TS, by its partial fractions."""
    p = PARAMETERS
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
        e = np.exp(pole * TS)
        total = total + residue / pole * (e - 1) / (z - e)
    return total


def response(a, b, c, d, point):
    return (c @ np.linalg.solve(point * np.eye(len(a)) - a, b) + d)[0, 0]


def check(matrices, name):
    a, b, c, d, ad, bd, cd, dd = (np.asarray(matrices[k], dtype=float) for k in
                                  ("A", "B", "C", "D", "Ad", "Bd", "Cd", "Dd"))
    for hz in FREQUENCIES:
        w = 2 * np.pi * hz
        expected = continuous_response(1j * w)
        got = response(a, b, c, d, 1j * w)
        assert abs(got - expected) <= RELATIVE * abs(expected), (name, "continuous", hz, got, expected)
        z = np.exp(1j * w * TS)
        expected = discrete_response(z)
        got = response(ad, bd, cd, dd, z)
        assert abs(got - expected) <= RELATIVE * abs(expected), (name, "discrete", hz, got, expected)


def read_matlab(text):
    """name -> value of the script's `name = number;` and `name = [ rows ];` assignments."""
    values = {}
    for name, number in re.findall(r"^(\w+) = ([-+0-9.e]+);", text, re.M):
        values[name] = float(number)
    for name, body in re.findall(r"^(\w+) = \[\n(.*?)\n\];", text, re.M | re.S):
        values[name] = [[float(x) for x in row.split(",")] for row in body.split("\n")]
    for name, body in re.findall(r"^(\w+) = \[([-+0-9.e, ]*)\];", text, re.M):
        values[name] = [float(x) for x in body.split(",")] if body else []
    return values


@pytest.fixture(scope="module")
def exported(binary, tmp_path_factory):
    folder = tmp_path_factory.mktemp("ss")
    model = folder / "creep_model.json"
    model.write_text(json.dumps(MODEL))
    files = {}
    for fmt, name in (("ss-python", "plant_ss.py"), ("ss-matlab", "plant_ss.m")):
        files[fmt] = folder / name
        code, _, err = run_cli(binary, "export", "--gains", TABLE, "--model", model, "--format", fmt,
                               "--out", files[fmt])
        assert code == 0, err
    return files


def test_python_file_reproduces_the_frequency_response(exported):
    module = runpy.run_path(str(exported["ss-python"]))
    check(module, "ss-python")
    assert module["Ts"] == TS
    for key, name in (("dp", "dp"), ("A", "bw_A"), ("B", "bw_B"), ("C", "bw_C"), ("a", "a"), ("b", "b")):
        assert module[name] == PARAMETERS[key], name
    assert (module["U_min"], module["U_max"]) == (-10.0, 10.0)  # the table's range
    assert list(module["creep_tau"]) == [c["tau"] for c in PARAMETERS["creep"]]
    assert list(module["creep_k"]) == [c["k"] for c in PARAMETERS["creep"]]
    assert module["input_delay_s"] == 4 * 1e-4 and module["input_delay_samples"] == 2
    assert module["state_names"] == ["x", "x_dot", "c_1", "c_2"]


def test_matlab_file_reproduces_the_frequency_response(exported):
    values = read_matlab(exported["ss-matlab"].read_text())
    check(values, "ss-matlab")
    module = runpy.run_path(str(exported["ss-python"]))
    for name in ("A", "B", "C", "D", "Ad", "Bd", "Cd", "Dd"):
        assert np.array_equal(np.asarray(values[name]), module[name]), name
    for name in ("a", "b", "dp", "bw_A", "bw_B", "bw_C", "U_min", "U_max", "Ts", "input_delay_s",
                 "input_delay_samples"):
        assert values[name] == module[name], name
    assert values["creep_tau"] == list(module["creep_tau"])
    assert values["creep_k"] == list(module["creep_k"])
