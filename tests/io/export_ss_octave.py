"""export --format ss-matlab, run in Octave: sys_c and sys_d reproduce the model's response.

For data/paper_model.json and for a model with two creep elements and an input delay
(python/tests/plant_response.py, CREEP_MODEL), the real binary writes the script; Octave
(`pkg load control`) runs it, checks there that sys_d.Ts is the table's Ts and that the named
constants are the model's, and writes squeeze(freqresp(sys, w)) of sys_c and sys_d at 50
frequencies from 1 Hz to 2 kHz. Those must match the model's exact response (the continuous
transfer function and its zero-order hold, plant_response.py) to RELATIVE.
Exit 77 (CTest's SKIP_RETURN_CODE) when Octave or its control package is missing.
Usage: export_ss_octave.py --binary <piezotune> --source <repository> --work <folder>
"""
import argparse
import json
import pathlib
import shutil
import subprocess
import sys
import time

import numpy as np

FREQUENCIES = np.logspace(0, np.log10(2000.0), 50)  # Hz
RELATIVE = 1e-9
SKIP = 77
OCTAVE = ["--no-gui", "--norc", "--quiet", "--no-history"]  # no history file to save at exit


def octave_literal(value):
    """A number or a list as Octave reads it back exactly (Python's shortest round trip)."""
    if isinstance(value, list):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))


def octave_checks(parameters, table, delay_samples, delay_seconds):
    """Octave lines that fail the run unless each named constant has the model's (or table's) value."""
    ts, limit = table["sample_time"], table["saturation"]  # a symmetric range: its upper end
    expected = {"a": parameters["a"], "b": parameters["b"], "dp": parameters["dp"], "bw_A": parameters["A"],
                "bw_B": parameters["B"], "bw_C": parameters["C"], "U_min": -limit, "U_max": limit, "Ts": ts, "input_delay_s": delay_seconds,
                "input_delay_samples": delay_samples,
                "creep_tau": [c["tau"] for c in parameters["creep"]],
                "creep_k": [c["k"] for c in parameters["creep"]]}
    lines = ["check('sys_d.Ts', sys_d.Ts, %s);" % octave_literal(ts),
             "check('sys_c.Ts', sys_c.Ts, 0);"]
    lines += ["check('%s', %s, %s);" % (name, name, octave_literal(value)) for name, value in expected.items()]
    return lines


DRIVER_HEAD = """\
try
  pkg load control
catch
  fprintf(2, 'Octave has no control package (%s)\\n', lasterr());
  exit(77);
end
printf('Octave %s, control %s\\n', version(), pkg('list', 'control'){1}.version);
function check(name, got, expected)
  if !isequal(got, expected)
    error('%s is %s, the model has %s', name, mat2str(got, 17), mat2str(expected, 17));
  end
end
"""

DRIVER_CASE = """\
clear variables
run('{script}');
w = 2 * pi * {frequencies};
H = squeeze(freqresp(sys_c, w));
Hd = squeeze(freqresp(sys_d, w));
{checks}
out = fopen('{out}', 'w');
fprintf(out, '%.17g %.17g %.17g %.17g\\n', [real(H(:)), imag(H(:)), real(Hd(:)), imag(Hd(:))].');
fclose(out);
printf('{name}: sys_c %d states, sys_d %d states at Ts = %g s: constants as the model''s\\n', \
rows(sys_c.a), rows(sys_d.a), sys_d.Ts);
"""


def export(binary, work, name, model, table):
    script = work / (name + "_ss.m")
    p = subprocess.run([binary, "export", "--format", "ss-matlab", "--gains", str(table), "--model", str(model),
                        "--out", str(script)], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("export %s: exit %d: %s" % (model, p.returncode, p.stderr))
    return script


def worst_errors(parameters, ts, values):
    """The largest relative errors of Octave's sys_c and sys_d responses against the exact ones."""
    from plant_response import continuous_response, discrete_response
    w = 2 * np.pi * FREQUENCIES
    exact_c = np.array([continuous_response(parameters, 1j * x) for x in w])
    exact_d = np.array([discrete_response(parameters, ts, np.exp(1j * x * ts)) for x in w])
    got_c, got_d = values[:, 0] + 1j * values[:, 1], values[:, 2] + 1j * values[:, 3]
    return (np.max(np.abs(got_c - exact_c) / np.abs(exact_c)), np.max(np.abs(got_d - exact_d) / np.abs(exact_d)))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--source", required=True, type=pathlib.Path)
    parser.add_argument("--work", required=True, type=pathlib.Path)
    args = parser.parse_args()
    octave = shutil.which("octave")
    if octave is None:
        print("export_ss_octave: SKIPPED: octave is not installed "
              "(scripts/install_deps.sh installs octave and octave-control)")
        return SKIP
    sys.path.insert(0, str(args.source / "python" / "tests"))
    from plant_response import CREEP_MODEL
    shutil.rmtree(args.work, ignore_errors=True)
    args.work.mkdir(parents=True)
    table = args.source / "data" / "paper_table2.json"
    table_json = json.loads(table.read_text())
    ts = table_json["sample_time"]
    creep_file = args.work / "creep_model.json"
    creep_file.write_text(json.dumps(CREEP_MODEL))
    paper_file = args.source / "data" / "paper_model.json"
    cases = [("paper", paper_file, json.loads(paper_file.read_text())["parameters"], 0, 0.0),
             ("creep", creep_file, CREEP_MODEL["parameters"], 2, 4e-4)]
    driver = DRIVER_HEAD
    for name, model, parameters, delay_samples, delay_seconds in cases:
        driver += DRIVER_CASE.format(script=export(args.binary, args.work, name, model, table), name=name,
                                     frequencies=octave_literal(list(FREQUENCIES)), out=args.work / (name + ".txt"),
                                     checks="\n".join(octave_checks(parameters, table_json, delay_samples, delay_seconds)))
    (args.work / "driver.m").write_text(driver)
    start = time.monotonic()
    p = subprocess.run([octave, *OCTAVE, str(args.work / "driver.m")], capture_output=True, text=True)
    print(p.stdout, end="")
    print(p.stderr, end="", file=sys.stderr)
    if p.returncode == SKIP:
        print("export_ss_octave: SKIPPED: octave-control is not installed (scripts/install_deps.sh)")
        return SKIP
    if p.returncode != 0:
        print("export_ss_octave: FAILED: Octave exited with %d" % p.returncode)
        return 1
    failed = False
    for name, _, parameters, _, _ in cases:
        values = np.loadtxt(args.work / (name + ".txt"), ndmin=2)
        if values.shape != (len(FREQUENCIES), 4):
            print("export_ss_octave: FAILED: %s: Octave wrote %s values, not %d x 4" % (name, values.shape,
                                                                                        len(FREQUENCIES)))
            return 1
        worst_c, worst_d = worst_errors(parameters, ts, values)
        failed |= not (worst_c <= RELATIVE and worst_d <= RELATIVE)
        print("%s: freqresp at %d frequencies, 1 Hz to 2 kHz, max relative error: sys_c %.2e, sys_d %.2e "
              "(bound %.0e)" % (name, len(FREQUENCIES), worst_c, worst_d, RELATIVE))
    print("export_ss_octave: Octave ran for %.1f s" % (time.monotonic() - start))
    if failed:
        print("export_ss_octave: FAILED: a response is off the model's by more than %.0e" % RELATIVE)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
