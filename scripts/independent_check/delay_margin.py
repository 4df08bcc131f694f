"""The delay margins of a gain table, checked with the independent closed loop (closed_loop.py).

usage: /usr/bin/python3 delay_margin.py --model MODEL.json --gains GAINS.json --spec SPEC.json
           --json OUT.json

For every column whose table records a delay margin m (columns[].margins.delay, written by
`piezotune tune --margins`), the independent loop runs the column's own reference (and, for
a step column, judges its overshoot and settling) at every spec delay plus m, and plus m + 1,
with the spec's sensor noise (another noise stream than piezotune's), over the nominal plant
and the feasible corners of the box (no draws). The verdict is the column's own requirements
it can measure (max_error_percent; a step column's settling_time and max_overshoot_percent)
and the required command range. Writes, per column: the margin, and at m and m + 1 the worst
value of each requirement with its plant, and whether they all hold.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
CHECKS = (("max_error_percent", "max_err_pct", 1.0), ("settling_time", "settling_s", 1.0),
          ("max_overshoot_percent", "overshoot_pct", 1.0))


def load(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def run_at(args, column, delays, work):
    out = os.path.join(work, "%s_%s.json" % (column, "_".join(map(str, delays))))
    subprocess.run([sys.executable, os.path.join(HERE, "closed_loop.py"), "--model", args.model,
                    "--gains", args.gains, "--spec", args.spec, "--noise", "1", "--columns", column,
                    "--delays", ",".join(map(str, delays)), "--json", out],
                   check=True, stdout=subprocess.DEVNULL)
    return load(out)["columns"][0]["own"]["worst"]


def verdict(worst, requirements, u_limit):
    rows, holds = [], True
    for name, key, _ in CHECKS:
        if name in requirements and key in worst:
            value = worst[key]["worst"]
            ok = value <= requirements[name]
            rows.append({"requirement": name, "required": requirements[name], "worst": value,
                         "at": worst[key]["at"], "holds": ok})
            holds = holds and ok
    u = worst["max_abs_u"]["worst"]
    rows.append({"requirement": "max_abs_u", "required": u_limit, "worst": u,
                 "at": worst["max_abs_u"]["at"], "holds": u <= u_limit})
    return rows, holds and u <= u_limit


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for flag in ("--model", "--gains", "--spec", "--json"):
        ap.add_argument(flag, required=True)
    args = ap.parse_args()
    spec, table = load(args.spec), load(args.gains)
    delays = spec["measurement"]["delay"]
    delays = delays if isinstance(delays, list) else [delays]
    u_limit = float(spec.get("requirements", {}).get("max_abs_u", spec["saturation"]))
    requirements = {r["name"]: r.get("requirements", {}) for r in spec["references"]}
    report = {"gains": args.gains, "spec": args.spec, "columns": []}
    with tempfile.TemporaryDirectory() as work:
        for column in table["columns"]:
            margin = column.get("margins", {}).get("delay", {}).get("margin")
            if margin is None:
                continue
            name, m = column["name"], int(margin)
            entry = {"name": name, "margin": m}
            for tag, extra in (("at_margin", m), ("beyond", m + 1)):
                rows, holds = verdict(run_at(args, name, [d + extra for d in delays], work),
                                      requirements[name], u_limit)
                entry[tag] = {"extra_delay": extra, "rows": rows, "holds": holds}
                print("%s: delay +%d: %s" % (name, extra, "holds" if holds else "fails") + "".join(
                    "; %s %.4g (<= %g) at %s" % (r["requirement"], r["worst"], r["required"], r["at"])
                    for r in rows))
            report["columns"].append(entry)
    with open(args.json + ".tmp", "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)
    os.replace(args.json + ".tmp", args.json)


if __name__ == "__main__":
    main()
