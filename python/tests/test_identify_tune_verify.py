"""identify(), tune() and verify() against the command line on the same inputs."""
import csv
import json
import os
import signal
import threading
import time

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


def test_identify_errors_name_the_field_the_command_line_its_flag(binary, tmp_path):
    with pytest.raises(pt.InputError,
                       match=r"^IdentificationOptions::fixed: unknown parameter 'alpha' \(expected some of a, b, dp"):
        pt.identify(RECORDS, fixed=["alpha"])
    code, _, stderr = run_cli(binary, "identify", "--data", RECORDS[0], "--fix", "alpha", "--out", tmp_path / "m.json",
                              check=False)
    assert code == 2
    assert stderr.startswith("piezotune identify: error: --fix: unknown parameter 'alpha' (expected some of a, b, dp")


def write_lab_record(path, header, t, u, y_um):
    """A lab's CSV: a sample counter, the output, the time in ms, the voltage (header's order)."""
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for k in range(len(t)):
            f.write("%d,%.9g,%.9g,%.9g\n" % (k, y_um[k], t[k] * 1e3, u[k]))
    return path


def test_identify_takes_the_command_lines_columns_and_units(binary, tmp_path):
    t, u, y = columns(RECORDS[1])
    lab = write_lab_record(tmp_path / "lab.csv", ["sample", "pos", "time_ms", "voltage_V"], t, u, y * 1e6)
    with pytest.raises(pt.InputError) as error:
        pt.identify([lab], structure="hysteresis", output_column="pos")
    assert str(error.value) == ("%s: line 1: column 'pos' (output) has no unit: write it in the header, as pos_um "
                                "or 'pos [um]', or give output_unit" % lab)
    fit = pt.identify([lab], structure="hysteresis", output_column="pos", output_unit="um")
    out = tmp_path / "m.json"
    run_cli(binary, "identify", "--data", lab, "--structure", "hysteresis", "--output-col", "pos", "--output-unit",
            "um", "--out", out)
    assert json.loads(out.read_text())["parameters"] == fit.model.parameters
    source = fit.model.to_dict()["sources"][0]["columns"]
    assert source["output"] == {"name": "pos", "unit": "um"} and source["time"] == {"name": "time_ms", "unit": "ms"}

    # The same file read in nm: dp is still in the range of piezo gains, dp*U is not.
    slip = pt.identify([lab], structure="hysteresis", output_column="pos", output_unit="nm")
    assert ("the identified range dp*U = 68 nm (dp = 6.8e-09 m/V, U = 10 V) is outside 1 um..1 mm, the range of "
            "piezo actuators; the output column was read as \"pos\" in nm (%s): is the unit right?" % lab
            ) in slip.model.warnings


def test_identify_names_every_missing_unit_at_once(binary, tmp_path):
    t, u, y = columns(RECORDS[1])
    bare = write_lab_record(tmp_path / "bare.csv", ["sample", "y", "t", "u"], t, u, y * 1e6)
    with pytest.raises(pt.InputError) as error:
        pt.identify([bare])
    assert str(error.value) == ("%s: line 1: columns 't' (time), 'u' (input) and 'y' (output) have no unit: write "
                                "them in the header, as t_ms, u_mV and y_um, or give time_unit, input_unit and "
                                "output_unit" % bare)
    with pytest.raises(pt.InputError) as error:
        pt.identify([bare], time_unit="ms")
    assert str(error.value).endswith("columns 'u' (input) and 'y' (output) have no unit: write them in the header, as "
                                     "u_mV and y_um, or give input_unit and output_unit")
    # The command line says the same with its flags.
    code, _, stderr = run_cli(binary, "identify", "--data", bare, "--out", tmp_path / "m.json", check=False)
    assert code == 2
    assert stderr == ("piezotune identify: error: %s: line 1: columns 't' (time), 'u' (input) and 'y' (output) have "
                      "no unit: write them in the header, as t_ms, u_mV and y_um, or give --time-unit, --input-unit "
                      "and --output-unit\n" % bare)
    assert pt.identify([bare], structure="hysteresis", time_unit="ms", input_unit="V", output_unit="um").usable
    # Arrays are in s, V and m: a unit for them is a mistake, not a conversion.
    with pytest.raises(pt.InputError, match=r"^record 0: time_unit 'ms' is for the columns of a CSV file; arrays are "
                                            r"in s, V and m$"):
        pt.identify([(t, u, y)], time_unit="ms")


@pytest.fixture(scope="module")
def model():
    return pt.Model.read(DATA / "paper_model.json")


@pytest.fixture(scope="module")
def spec():
    return pt.Spec.read(SMALL_SPEC)


def test_tune_is_the_command_line_and_reports_progress(binary, model, spec, tmp_path):
    calls = []
    inside = threading.Lock()

    def progress(fraction, detail):
        # One call at a time: a second one while this one runs would find the lock taken.
        assert inside.acquire(blocking=False), "progress callbacks overlap"
        calls.append((fraction, detail, threading.get_ident()))
        time.sleep(0.001)
        inside.release()

    outcome = pt.tune(spec, model, threads=2, progress=progress)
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
    falsy = pt.tune(spec, model, progress=lambda f, d: np.False_)  # numpy's False stops too
    assert not falsy.complete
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


def test_verify_margins_are_the_command_lines(binary, model, spec, tmp_path):
    # The tuned table of this tiny budget misses the spec; its baseline's 10 Hz gains meet it.
    table = pt.tune(spec, model).table.to_dict()
    baseline = pt.GainTable.read(DATA / "paper_table2.json").to_dict()
    table["columns"][0]["gains"] = next(c["gains"] for c in baseline["columns"] if c["name"] == "10Hz")
    gains_file = tmp_path / "g.json"
    pt.GainTable.from_dict(table).write(gains_file)
    gains = pt.GainTable.read(gains_file)
    plain = pt.verify(model, gains, spec)
    assert plain.margins == {} and "margins" not in plain.to_dict()
    result = pt.verify(model, gains, spec, margins=True)
    cli = cli_json(binary, "verify", "--model", DATA / "paper_model.json", "--gains", gains_file, "--spec",
                   SMALL_SPEC, "--margins", "--json", "--quiet")
    assert list(result.margins) == ["10Hz"]
    assert result.margins == cli["margins"] == result.to_dict()["margins"]
    assert result.passed
    delay = result.margins["10Hz"]["delay"]
    assert delay["unit"] == "samples" and delay["applies"] and delay["margin"] is not None
    assert result.to_dict()["rows"] == cli["rows"]


def test_verify_sensitivity_is_the_command_lines(binary, model, spec, tmp_path):
    gains_file = tmp_path / "g.json"
    pt.tune(spec, model).table.write(gains_file)
    gains = pt.GainTable.read(gains_file)
    plain = pt.verify(model, gains, spec)
    assert plain.sensitivity == {} and "sensitivity" not in plain.to_dict()
    result = pt.verify(model, gains, spec, sensitivity=True)
    cli = cli_json(binary, "verify", "--model", DATA / "paper_model.json", "--gains", gains_file, "--spec",
                   SMALL_SPEC, "--sensitivity", "--json", "--quiet")

    def untimed(by_column):  # each column's "seconds" is the wall time of its stepped sines
        return {name: {k: v for k, v in s.items() if k != "seconds"} for name, s in by_column.items()}

    assert list(result.sensitivity) == ["10Hz"]
    assert untimed(result.sensitivity) == untimed(cli["sensitivity"]) == untimed(result.to_dict()["sensitivity"])
    column = result.sensitivity["10Hz"]
    assert column["runs"] > 0 and column["peak_db"] is not None
    assert len(column["curves"]) == 2  # at the reference's amplitude and at the small one
    assert result.to_dict()["rows"] == cli["rows"]


def test_ctrl_c_stops_a_tune(model):
    spec = pt.Spec.read(DATA / "paper_spec.json")  # about a minute of work
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        pt.tune(spec, model, threads=1)
    assert time.monotonic() - start < 15.0


def test_a_model_in_memory_has_no_checksum_and_no_other_model_note(binary, spec, tmp_path):
    d = pt.Model.read(DATA / "paper_model.json").to_dict()
    mine = pt.Model.from_dict(d, "mine")
    assert mine.sha256 == ""
    table = pt.tune(spec, mine).table
    assert table.to_dict()["model"]["sha256"] in ("", None) or "sha256" not in table.to_dict()["model"]
    mine.write(tmp_path / "m.json")
    table.write(tmp_path / "g.json")
    code, _, stderr = run_cli(binary, "verify", "--model", tmp_path / "m.json", "--gains", tmp_path / "g.json",
                              "--spec", SMALL_SPEC, "--quiet")
    assert "another model" not in stderr
    # A table made for another file's model says so, here as on the command line.
    other = pt.Model.read(DATA / "paper_model.json")
    made_for_file = pt.tune(spec, other).table
    changed = dict(d, description="another")
    elsewhere = tmp_path / "other.json"
    pt.Model.from_dict(changed).write(elsewhere)
    notes = pt.verify(pt.Model.read(elsewhere), made_for_file, spec).to_dict()["notes"]
    assert any("was made for another model" in n for n in notes)


def test_identify_records_checksums_of_files_and_of_arrays(tmp_path, monkeypatch):
    import hashlib
    t, u, y = columns(RECORDS[1])
    monkeypatch.chdir(tmp_path)
    (tmp_path / "record 1").write_text("a file named like the in-memory record")
    fit = pt.identify([RECORDS[0], (t, u, y)], structure="dynamics")
    sources = fit.model.to_dict()["sources"]
    assert sources[0]["sha256"] == hashlib.sha256(RECORDS[0].read_bytes()).hexdigest()
    assert sources[1]["sha256"] == hashlib.sha256(t.tobytes() + u.tobytes() + y.tobytes()).hexdigest()
