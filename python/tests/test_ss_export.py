"""export --format ss-python | ss-matlab: the exported models reproduce the plant's frequency response.

The Python file is imported with numpy alone (python-control is not in Debian 12); the MATLAB
file's matrix literals are parsed here. Both are evaluated as C (jwI - A)^-1 B + D and
Cd (zI - Ad)^-1 Bd + Dd, z = exp(jw Ts), against the model's response written out from its
parameters (plant_response.py): the continuous transfer function and its zero-order hold.
Octave runs the MATLAB file itself in tests/io/export_ss_octave.py (CTest export_ss_octave).
"""
import json
import re
import runpy

import numpy as np
import pytest

from conftest import DATA, run_cli
from plant_response import CREEP_MODEL, continuous_response, discrete_response

MODEL = CREEP_MODEL  # two creep elements and an input delay of 4 samples at 10 kHz
PARAMETERS = MODEL["parameters"]
TABLE = DATA / "paper_table2.json"
TS = 2e-4  # the table's
FREQUENCIES = np.logspace(0, np.log10(2000.0), 50)  # Hz
RELATIVE = 1e-9  # the bound; a 4x4 complex solve, the poles well separated


def response(a, b, c, d, point):
    return (c @ np.linalg.solve(point * np.eye(len(a)) - a, b) + d)[0, 0]


def check(matrices, name):
    a, b, c, d, ad, bd, cd, dd = (np.asarray(matrices[k], dtype=float) for k in
                                  ("A", "B", "C", "D", "Ad", "Bd", "Cd", "Dd"))
    for hz in FREQUENCIES:
        w = 2 * np.pi * hz
        expected = continuous_response(PARAMETERS, 1j * w)
        got = response(a, b, c, d, 1j * w)
        assert abs(got - expected) <= RELATIVE * abs(expected), (name, "continuous", hz, got, expected)
        z = np.exp(1j * w * TS)
        expected = discrete_response(PARAMETERS, TS, z)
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
