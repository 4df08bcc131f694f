"""identify(), tune() and verify() against the command line on the same inputs."""
import csv
import json
import threading

import numpy as np
import pytest

import piezotune as pt
from conftest import DATA, SMALL_SPEC, cli_json, run_cli

RECORDS = [DATA / "step_5V_100kHz.csv", DATA / "sine_10V_1Hz.csv"]


def columns(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    assert header == ["t_s", "u_V", "y_m"]
    return values[:, 0], values[:, 1], values[:, 2]


def test_identify_from_paths_and_arrays_is_the_command_line(binary, tmp_path):
    from_paths = pt.identify(RECORDS, structure="dynamics", threads=1)
    arrays = [columns(RECORDS[0]), dict(zip("tuy", columns(RECORDS[1])))]
    from_arrays = pt.identify(arrays, structure="dynamics", threads=2)
    assert from_arrays.model.parameters == from_paths.model.parameters
    out = tmp_path / "m.json"
    code, stdout, _ = run_cli(binary, "identify", "--data", RECORDS[0], "--data", RECORDS[1], "--structure",
                              "dynamics", "--out", out)
    assert code == 0
    assert json.loads(out.read_text())["parameters"] == from_paths.model.parameters
    def untimed(report):
        return [line for line in report.splitlines() if "time:" not in line]
    assert untimed(from_paths.report) == untimed(stdout) and from_paths.usable


def test_identify_bad_arrays():
    t = np.arange(100) * 1e-3
    with pytest.raises(pt.InputError, match=r"^record 0: t\[50\]: .*must increase strictly"):
        tt = t.copy()
        tt[50] = tt[49]
        pt.identify([(tt, np.zeros(100), np.zeros(100))])
    with pytest.raises(pt.InputError, match=r"^record 0: y\[3\]: is not finite"):
        y = np.zeros(100)
        y[3] = np.nan
        pt.identify([(t, np.zeros(100), y)])
    with pytest.raises(pt.InputError, match="must be equal"):
        pt.identify([(t, np.zeros(99), np.zeros(100))])
    with pytest.raises(pt.InputError, match="non-uniform sampling"):
        tt = t.copy()
        tt[10:] += 5e-4
        pt.identify([(tt, np.zeros(100), np.zeros(100))])


@pytest.fixture(scope="module")
def model():
    return pt.Model.read(DATA / "paper_model.json")


@pytest.fixture(scope="module")
def spec():
    return pt.Spec.read(SMALL_SPEC)


def test_tune_is_the_command_line_and_reports_progress(binary, model, spec, tmp_path):
    calls = []
    outcome = pt.tune(spec, model, threads=2, progress=lambda f, d: calls.append((f, d, threading.get_ident())))
    assert outcome.complete and outcome.table is not None and not outcome.refused
    out = tmp_path / "g.json"
    code, stdout, _ = run_cli(binary, "tune", "--model", DATA / "paper_model.json", "--spec", SMALL_SPEC,
                              "--out", out, "--quiet")
    assert code == 0
    cli = json.loads(out.read_text())
    mine = outcome.table.to_dict()
    assert [c["gains"] for c in mine["columns"]] == [c["gains"] for c in cli["columns"]]
    assert mine["columns"][0]["metrics"] == cli["columns"][0]["metrics"]
    assert "10Hz" in outcome.summary and outcome.evaluations > 0
    fractions = [f for f, _, _ in calls]
    assert len(calls) >= outcome.evaluations and fractions == sorted(fractions) and 0 < fractions[-1] <= 1
    assert all("evaluations" in d for _, d, _ in calls)


def test_a_progress_callback_stops_and_raises(model, spec):
    seen = []

    def stop_after_three(fraction, detail):
        seen.append(fraction)
        return len(seen) < 3

    stopped = pt.tune(spec, model, progress=stop_after_three)
    assert not stopped.complete and len(seen) == 3
    full = pt.tune(spec, model)
    assert stopped.evaluations < full.evaluations

    def fail(fraction, detail):
        raise RuntimeError("from the callback")

    with pytest.raises(RuntimeError, match="from the callback"):
        pt.tune(spec, model, progress=fail)


def test_verify_is_the_command_line(binary, model, spec, tmp_path):
    table = pt.tune(spec, model).table
    gains_file = tmp_path / "g.json"
    table.write(gains_file)
    gains = pt.GainTable.read(gains_file)
    told = []
    result = pt.verify(model, gains, spec, progress=lambda f, d: told.append(f))
    args = ["--model", DATA / "paper_model.json", "--gains", gains_file, "--spec", SMALL_SPEC, "--quiet"]
    code, stdout, _ = run_cli(binary, "verify", *args)
    assert result.passed == (code == 0)
    assert result.table in stdout
    cli = cli_json(binary, "verify", *args, "--json")
    mine = result.to_dict()
    assert mine["rows"] == cli["rows"] and mine["pass"] == cli["pass"]
    assert told and told[-1] == 1.0
