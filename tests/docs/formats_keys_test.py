#!/usr/bin/python3
"""Keeps docs/formats.md honest: every JSON key path (and CSV column) that the project's
own files contain must be documented there.

Usage: formats_keys_test.py BINARY SOURCE_DIR [WORK_DIR]

The files: the bundled data/paper_model.json, data/paper_spec*.json, data/paper_table2.json,
the report test's fixtures (tests/report/data/*.json), tests/docs/small_spec.json, and what
the binary writes here in about 5 s: identify (joint with held-out records, hysteresis with
a creep element, armax), tune --margins of tests/docs/small_spec.json, export (json and
csv), verify --json --margins --sensitivity, simulate (a column, a sweep, --trace), validate (a
sine and the chirp) and frf --model of the chirp.

Convention in docs/formats.md (see its section "How this page is checked"):
  <!-- keys: KIND -->                 the tables that follow document KIND (until the next
                                      keys marker; "none" stops); a row documents the path
                                      in backticks at the start of its first cell
  <!-- nested: KIND PATH = KIND2 -->  in KIND, the fields under PATH are those of KIND2
                                      (a '*' segment of PATH matches any key)
Paths: object keys joined by '.', array elements as '[]' (columns[].gains.beta), a '*'
segment matches any key (fit_report.armax.std_errors.*). CSV kinds list column names.

Exit 0 when every key is documented, 1 with the list of undocumented keys (or a failed
command). The check runs once more with one documented row removed, and must then fail:
a checker that finds nothing would pass silently otherwise.
"""

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

KEYS_MARKER = re.compile(r"^<!--\s*keys:\s*(\S+)\s*-->$")
NESTED_MARKER = re.compile(r"^<!--\s*nested:\s*(\S+)\s+(\S+)\s*=\s*(\S+)\s*-->$")
ROW_PATH = re.compile(r"^\|\s*`([^`]+)`")


def parse_doc(path):
    """{kind: set of path patterns}, [(kind, prefix, kind2)]."""
    documented, nested = {}, []
    kind = None
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.strip()  # markers stand on lines of their own
            m = NESTED_MARKER.match(line)
            if m:
                nested.append((m.group(1), m.group(2), m.group(3)))
                continue
            m = KEYS_MARKER.match(line)
            if m:
                kind = None if m.group(1) == "none" else m.group(1)
                continue
            if kind is None:
                continue
            m = ROW_PATH.match(line)
            if m:
                documented.setdefault(kind, set()).add(m.group(1).strip())
    return documented, nested


def walk(value, prefix, out):
    if isinstance(value, dict):
        for key, item in value.items():
            path = prefix + "." + key if prefix else key
            out.add(path)
            walk(item, path, out)
    elif isinstance(value, list):
        for item in value:
            walk(item, prefix + "[]", out)


def matches(pattern, path):
    p, q = pattern.split("."), path.split(".")
    if len(p) != len(q):
        return False
    for a, b in zip(p, q):
        if a == b:
            continue
        if a.startswith("*") and a[1:] == re.sub(r"^[^\[]*", "", b):
            continue  # '*' matches the key, any '[]' suffix must agree
        return False
    return True


def is_documented(kind, path, documented, nested, depth=0):
    if depth > 10:
        return False
    if any(matches(p, path) for p in documented.get(kind, ())):
        return True
    segments = path.split(".")
    for k, prefix, kind2 in nested:
        n = len(prefix.split("."))  # a '*' segment of the prefix matches any key, as in a row
        if k == kind and len(segments) > n and matches(prefix, ".".join(segments[:n])):
            if is_documented(kind2, ".".join(segments[n:]), documented, nested, depth + 1):
                return True
    return False


def check(files, documented, nested):
    """The undocumented (kind, path, file) triples."""
    missing = []
    for kind, label, keys in files:
        for path in sorted(keys):
            if not is_documented(kind, path, documented, nested):
                missing.append((kind, path, label))
    return missing


def run(binary, args, cwd, allowed=(0,)):
    proc = subprocess.run([binary] + args, cwd=cwd, capture_output=True, text=True)
    if proc.returncode not in allowed:
        sys.stderr.write("formats_keys_test: `piezotune %s` exited %d (expected %s):\n%s\n"
                         % (" ".join(args), proc.returncode, allowed, proc.stderr[-2000:]))
        sys.exit(1)
    return proc.stdout


def collect(binary, source, work):
    data = os.path.join(source, "data")
    model = os.path.join(data, "paper_model.json")
    spec = os.path.join(source, "tests", "docs", "small_spec.json")
    threads = ["--threads", "2"]
    fit = ["--data", os.path.join(data, "step_5V_100kHz.csv"),
           "--data", os.path.join(data, "sine_10V_0.1Hz.csv"),
           "--data", os.path.join(data, "sine_10V_1Hz.csv")]
    held_out = ["--validate", os.path.join(data, "heldout_sine_7V_0.5Hz.csv"),
                "--validate", os.path.join(data, "heldout_chirp_5V_10Hz-1kHz.csv")]
    w = lambda name: os.path.join(work, name)

    run(binary, ["identify"] + fit + held_out + ["--structure", "joint", "--max-delay", "2",
                                                 "--out", w("joint.json")] + threads, work)
    run(binary, ["identify", "--data", os.path.join(data, "sine_10V_0.1Hz.csv"),
                 "--data", os.path.join(data, "sine_10V_1Hz.csv"), "--structure", "hysteresis",
                 "--creep", "1", "--out", w("hysteresis.json")] + threads, work)
    run(binary, ["identify", "--data", os.path.join(data, "step_5V_100kHz.csv"),
                 "--structure", "armax", "--out", w("armax.json")] + threads, work)
    run(binary, ["tune", "--model", model, "--spec", spec, "--out", w("gains.json"), "--quiet",
                 "--margins"] + threads, work)
    run(binary, ["export", "--gains", w("gains.json"), "--format", "json", "--out", w("export.json")], work)
    run(binary, ["export", "--gains", w("gains.json"), "--format", "csv", "--out", w("export.csv")], work)
    verify = run(binary, ["verify", "--model", model, "--gains", w("gains.json"), "--spec", spec,
                          "--json", "--quiet", "--margins", "--sensitivity"] + threads, work, allowed=(0, 1))
    simulate = run(binary, ["simulate", "--model", model, "--gains", w("gains.json"),
                            "--trace", w("trace.csv"), "--quiet"] + threads, work)
    sweep = run(binary, ["simulate", "--model", model, "--gains", w("gains.json"), "--reference",
                         "sweep:from=1,to=100,points=3", "--duration", "0.2", "--quiet"] + threads, work)
    validate = run(binary, ["validate", "--model", w("joint.json"),
                            "--data", os.path.join(data, "heldout_sine_7V_0.5Hz.csv")], work)
    chirp = os.path.join(data, "heldout_chirp_5V_10Hz-1kHz.csv")
    validate_chirp = run(binary, ["validate", "--model", w("joint.json"), "--data", chirp], work)
    run(binary, ["frf", "--data", chirp, "--model", w("joint.json"), "--out", w("frf.json")], work)

    files = []  # (kind, label, set of key paths)

    def add_json(kind, label, doc):
        keys = set()
        walk(doc, "", keys)
        files.append((kind, label, keys))

    def add_file(kind, path):
        with open(path, encoding="utf-8") as f:
            add_json(kind, os.path.relpath(path, source) if path.startswith(source) else
                     os.path.basename(path), json.load(f))

    def add_csv(kind, path):
        with open(path, encoding="utf-8") as f:
            header = f.readline().strip()
        files.append((kind, os.path.basename(path), set(header.split(","))))

    add_file("model.json", model)
    for name in ("joint.json", "hysteresis.json", "armax.json"):
        add_file("model.json", w(name))
    for name in ("paper_spec.json", "paper_spec_simulation.json"):
        add_file("spec.json", os.path.join(data, name))
    add_file("spec.json", os.path.join(source, "tests", "report", "data", "paper_spec_v1.json"))
    add_file("spec.json", spec)
    add_file("gains.json", os.path.join(data, "paper_table2.json"))
    add_file("gains.json", os.path.join(source, "tests", "report", "data", "paper_spec_tuned.json"))
    add_file("gains.json", w("gains.json"))
    add_file("gains.json", w("export.json"))
    add_json("verify.json", "verify --json", json.loads(verify))
    add_json("simulate.json", "simulate", json.loads(simulate))
    add_json("simulate.json", "simulate --reference sweep:...", json.loads(sweep))
    add_json("validate.json", "validate", json.loads(validate))
    add_json("validate.json", "validate (chirp)", json.loads(validate_chirp))
    add_file("frf.json", w("frf.json"))
    add_csv("trace.csv", w("trace.csv"))
    add_csv("export.csv", w("export.csv"))
    return files


def main():
    if len(sys.argv) not in (3, 4):
        sys.stderr.write(__doc__)
        return 2
    binary, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    doc = os.path.join(source, "docs", "formats.md")
    work = sys.argv[3] if len(sys.argv) == 4 else tempfile.mkdtemp(prefix="piezotune_docs_")
    os.makedirs(work, exist_ok=True)
    try:
        documented, nested = parse_doc(doc)
        for kind, _, kind2 in nested:
            for k in (kind, kind2):
                if k not in documented:
                    print("formats_keys_test: %s: a nested marker names kind '%s', which has no table"
                          % (doc, k))
                    return 1
        files = collect(binary, source, work)
        total = sum(len(keys) for _, _, keys in files)
        missing = check(files, documented, nested)
        if missing:
            print("formats_keys_test: %d key(s) not documented in %s (add a row whose first cell is "
                  "the path in backticks, under the file's <!-- keys: KIND --> marker):" % (len(missing), doc))
            for kind, path, label in missing:
                print("  %s: %s   (seen in %s)" % (kind, path, label))
            return 1
        # The checker must be able to fail: without the row of parameters.a it must.
        reduced = {k: set(v) for k, v in documented.items()}
        reduced["model.json"].discard("parameters.a")
        if not any(p == "parameters.a" for _, p, _ in check(files, reduced, nested)):
            print("formats_keys_test: self-check failed: removing the row `parameters.a` was not noticed")
            return 1
        print("formats_keys_test: %d key paths in %d files, all documented in %s"
              % (total, len(files), os.path.relpath(doc, source)))
        return 0
    finally:
        if len(sys.argv) != 4:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
