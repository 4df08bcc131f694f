"""The results tables, written from the files scripts/main_job.sh just wrote.

usage: results.py OUT [--update | --check] [--root DIR]

Reads OUT/gains.json (with its columns' margins), OUT/verify.json, OUT/verify_table2.json,
OUT/independent.json, OUT/independent_delay_margin.json, OUT/independent_sensitivity.json and
the same under OUT/known_delay/,
and writes OUT/results.md: the headline, margins and sensitivity tables (README.md,
"Results"), and the margins' limits and the requirement tables (docs/results.md). Each table sits in README.md or
docs/results.md between `<!-- results:NAME begin -->` and `<!-- results:NAME end -->`.
  --update  rewrites those blocks from OUT;
  --check   exit 1, naming each differing line, when a committed block differs from what
            OUT gives (every number is compared to the digits the table shows);
  --root    the folder holding README.md and docs/ (default: this repository).
Nothing but the standard library: it runs wherever the main job runs.
"""

import json
import math
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGES = {"headline": ["README.md", "docs/results.md"],
         "margins": ["README.md", "docs/results.md"],
         "margin_limits": ["docs/results.md"],
         "sensitivity": ["README.md", "docs/results.md"],
         "requirements": ["docs/results.md"]}
UNITS = {"max_error_percent": ("%", 1, "{:.3f}"), "max_abs_u": ("V", 1, "{:.2f}"),
         "settling_time": ("ms", 1e3, "{:.1f}"), "max_overshoot_percent": ("%", 1, "{:.1f}"),
         "min_bandwidth": ("Hz", 1, "{:.0f}"), "column_present": ("", 1, "{:.0f}")}
LABELS = {"settling_time": "2 % settling", "max_overshoot_percent": "overshoot",
          "min_bandwidth": "closed-loop bandwidth"}


def load(folder, name):
    with open(folder / name, encoding="utf-8") as f:
        return json.load(f)


class Run:
    """One spec's files: the gain table, verify's JSON and the independent check's JSON."""

    def __init__(self, folder, table2=False):
        self.gains = {c["name"]: c for c in load(folder, "gains.json")["columns"]}
        self.verify = load(folder, "verify.json")
        self.independent = {c["name"]: c for c in load(folder, "independent.json")["columns"]}
        self.table2 = load(folder, "verify_table2.json") if table2 else None

    def row(self, column, requirement, verify=None):
        for r in (verify or self.verify)["rows"]:
            if r["column"] == column and r["requirement"] == requirement:
                return r
        return None

    def worst_independent(self, column, key):
        return self.independent[column]["own"]["worst"][key]["worst"]


def value(requirement, number, infinite=False):
    unit, scale, form = UNITS[requirement]
    if infinite or not math.isfinite(number):
        return "diverged"
    return (form.format(number * scale) + " " + unit).strip()


def rough(number, unit):
    """A number far off its target, to the digits that matter: 1968 %, 2.2e5 V."""
    if not math.isfinite(number):
        return "diverged"
    text = f"{number:.0f}" if number < 1e4 else f"{number:.1e}".replace("e+0", "e").replace("e+", "e")
    return f"{text} {unit}"


def achieved(row, strong_if_missed=True):
    if row is None:
        return ""
    text = value(row["requirement"], row["achieved"], row["achieved_is_infinite"])
    return f"**{text}**" if strong_if_missed and not row["pass"] else text


def target(row):
    unit, scale, _ = UNITS[row["requirement"]]
    return f"{row['comparison']} {row['required'] * scale:g} {unit}".strip()


def headline(paper, known):
    lines = ["| column | target | piezotune, worst case | independent check | misalignment floor "
             "| max \\|u_cmd\\| | the paper's Table 2 gains | known delay, floor 0: piezotune / "
             "independent (target) |", "|---|---|---|---|---|---|---|---|"]
    for name, column in paper.gains.items():
        if column["metrics"].get("misalignment_floor_percent") is None:
            continue
        err, u = paper.row(name, "max_error_percent"), paper.row(name, "max_abs_u")
        t2_err, t2_u = (paper.row(name, r, paper.table2) for r in ("max_error_percent", "max_abs_u"))
        k_err = known.row(name, "max_error_percent")
        floor = value("max_error_percent", column["metrics"]["misalignment_floor_percent"])
        independent = value("max_error_percent", paper.worst_independent(name, "max_err_pct"))
        k_ind = value("max_error_percent", known.worst_independent(name, "max_err_pct"))
        table2 = f"{rough(t2_err['achieved'], '%')} ({rough(t2_u['achieved'], 'V')})"
        lines.append(f"| {name} | {target(err)} | {achieved(err)} | {independent} | {floor} | "
                     f"{achieved(u)} | {table2} | {achieved(k_err)} / {k_ind} ({target(k_err)}) |")
    step = [c for c, g in paper.gains.items() if g["metrics"].get("misalignment_floor_percent") is None]
    for name in step:
        for requirement, key in (("settling_time", "settling_s"),
                                 ("max_overshoot_percent", "overshoot_pct"), ("min_bandwidth", None)):
            row, k_row = paper.row(name, requirement), known.row(name, requirement)
            if row is None:
                continue
            independent = (value(requirement, paper.worst_independent(name, key)) if key else "")
            k_ind = (" / " + value(requirement, known.worst_independent(name, key))) if key else ""
            u = achieved(paper.row(name, "max_abs_u")) if requirement == "settling_time" else ""
            t2 = "no step column" if requirement == "settling_time" else ""
            lines.append(f"| {name}: {LABELS[requirement]} | {target(row)} | "
                         f"{achieved(row)} | {independent} | | {u} | {t2} | "
                         f"{achieved(k_row)}{k_ind} ({target(k_row)}) |")
    return lines


def requirements(title, run):
    lines = [f"**{title}** (verify, worst case over {run.verify['plants']} plants x "
             f"{run.verify['delays']} delay(s), {run.verify['scenarios']} runs):", "",
             "| column | requirement | required | achieved | plants meeting it | pass |",
             "|---|---|---|---|---|---|"]
    for r in run.verify["rows"]:
        meeting = f"{r['plants_meeting']} of {r['plants']}"
        lines.append(f"| {r['column']} | {r['requirement']} | {target(r)} | {achieved(r)} | "
                     f"{meeting} | {'yes' if r['pass'] else '**no**'} |")
    return lines


SHORT = {"max_error_percent": "error", "max_abs_u": "max \\|u\\|", "settling_time": "settling",
         "max_overshoot_percent": "overshoot", "min_bandwidth": "bandwidth",
         "diverged_runs": "diverged"}
KINDS = (("delay", "extra delay"), ("gain_low", "actuator gain, down"),
         ("gain_high", "actuator gain, up"), ("uncertainty", "uncertainty box"),
         ("noise", "sensor noise"))


def margin_value(kind, v):
    if v is None:
        return "none"
    if v == 0:
        return "0 samples" if kind == "delay" else "0 dB"
    if kind == "delay":
        return f"+{v:.0f} sample" + ("" if v == 1 else "s")
    if kind.startswith("gain"):
        return f"{v:+.1f} dB"
    if kind == "uncertainty":
        return f"x{v:.2f}"
    return f"{v * 1e9:.0f} nm"


def margin_cell(kind, m):
    """The margin and what fails one grid point beyond it."""
    text = margin_value(kind, m["margin"])
    if m["beyond_grid"]:
        return text + " or more"
    limit = m["limited_by"]
    return f"{text} ({SHORT.get(limit['requirement'], limit['requirement'])})"


def margins(run, independent):
    """Per column: each margin with the requirement that fails one step beyond, the loop's
    instability, and the independent loop's verdict at the delay margin and one beyond."""
    lines = ["| column | " + " | ".join(label for _, label in KINDS) +
             " | unstable at (delay; gain) | independent loop at +m / +m+1 |",
             "|---" * (len(KINDS) + 3) + "|"]
    checked = {c["name"]: c for c in independent["columns"]}
    for name, column in run.gains.items():
        m = column["margins"]
        cells = [margin_cell(kind, m[kind]) for kind, _ in KINDS]
        unstable = "; ".join(
            "stable" if m[k]["unstable"] is None else margin_value(k, m[k]["unstable"])
            for k in ("delay", "gain_low", "gain_high"))
        c = checked[name]
        ind = " / ".join(("holds" if c[t]["holds"] else "fails") for t in ("at_margin", "beyond"))
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {unstable} | {ind} |")
    return lines


def margin_limits(run):
    """What limits each margin: the requirement, its value and the plant one step beyond."""
    lines = ["| column | margin | first failure | requirement | achieved (required) | plant |",
             "|---|---|---|---|---|---|"]
    for name, column in run.gains.items():
        for kind, label in KINDS:
            m = column["margins"][kind]
            if m["beyond_grid"]:
                lines.append(f"| {name} | {label} | none within the grid | | | |")
                continue
            limit = m["limited_by"]
            r = limit["requirement"]
            shown = ((lambda x: f"{x:.4g}") if r not in UNITS else
                     (lambda x: (f"{x * UNITS[r][1]:.4g} " + UNITS[r][0]).strip()))
            lines.append(f"| {name} | {label} | {margin_value(kind, m['first_failure'])} | "
                         f"{r} | {shown(limit['achieved'])} ({shown(limit['required'])}) | "
                         f"{limit['plant']} |")
    return lines


def sensitivity(run, independent):
    """Per column: the peak of |S| over the robust set at the reference's amplitude and at a
    tenth of it (where, and on which run), the nominal run's, and the independent check's
    largest difference from the nominal S and T."""
    lines = ["| column | peak \\|S\\|, worst case: at the reference's amplitude | at a tenth of it "
             "| nominal plant | independent check of the nominal S and T |", "|---|---|---|---|---|"]
    checked = {(c["column"], c["amplitude_m"]): c for c in independent["columns"]}
    for name in run.gains:
        s = run.verify["sensitivity"][name]
        cells = []
        for c in s["curves"]:
            at = f"{c['peak_db']:.1f} dB at {c['peak_frequency_hz']:.0f} Hz"
            cells.append(at + f" ({c['worst_run']})" if not cells else at)
        big, small = (checked[(name, c["amplitude_m"])] for c in s["curves"])
        nominal = max(s["curves"][0]["nominal"]["s_magnitude_db"])
        diff_db = max(big["max_difference_db"], small["max_difference_db"])
        diff_deg = max(big["max_difference_deg"], small["max_difference_deg"])
        # Coarse bounds: the independent loop's last digits follow numpy's math library.
        agree = ("< 0.001 dB, < 0.01 degrees" if diff_db < 1e-3 and diff_deg < 1e-2 else
                 f"{diff_db:.2g} dB, {diff_deg:.2g} degrees")
        lines.append(f"| {name} | {cells[0]} | {cells[1]} | {nominal:.1f} dB | agrees: {agree} |")
    return lines


def blocks(out):
    paper = Run(out, table2=True)
    known = Run(out / "known_delay")
    independent_margins = load(out, "independent_delay_margin.json")
    independent_sensitivity = load(out, "independent_sensitivity.json")
    return {"headline": headline(paper, known),
            "margins": margins(paper, independent_margins),
            "margin_limits": margin_limits(paper),
            "sensitivity": sensitivity(paper, independent_sensitivity),
            "requirements": requirements("data/paper_spec.json", paper) + [""] +
                            requirements("data/paper_spec_known_delay.json", known)}


def marks(name):
    return f"<!-- results:{name} begin -->", f"<!-- results:{name} end -->"


def split(text, name, page):
    begin, end = marks(name)
    if text.count(begin) != 1 or text.count(end) != 1:
        sys.exit(f"results: {page}: expected one '{begin}' and one '{end}'")
    head, rest = text.split(begin)
    body, tail = rest.split(end)
    return head, body.strip("\n").split("\n"), tail


def main(argv):
    root = ROOT
    if "--root" in argv[2:-1]:
        at = argv.index("--root")
        root, argv = pathlib.Path(argv[at + 1]), argv[:at] + argv[at + 2:]
    if len(argv) < 2 or argv[2:] not in ([], ["--update"], ["--check"]):
        sys.exit(__doc__)
    out = pathlib.Path(argv[1])
    made = blocks(out)
    with open(out / "results.md", "w", encoding="utf-8") as f:
        for name, lines in made.items():
            f.write("\n".join(lines) + "\n\n")
    differing = 0
    for name, pages in PAGES.items():
        begin, end = marks(name)
        for page in pages:
            path = root / page
            head, committed, tail = split(path.read_text(encoding="utf-8"), name, page)
            if "--update" in argv:
                path.write_text(head + begin + "\n" + "\n".join(made[name]) + "\n" + end + tail,
                                encoding="utf-8")
                continue
            for i, (old, new) in enumerate(zip(committed + [""] * len(made[name]),
                                               made[name] + [""] * len(committed))):
                if old != new:
                    differing += 1
                    if "--check" in argv:
                        print(f"results: {page}, table '{name}', line {i + 1}:\n"
                              f"  committed: {old}\n  this run:  {new}", file=sys.stderr)
    print(f"results: wrote {out / 'results.md'}"
          + ("" if "--update" in argv else
             f"; {'the committed tables match this run' if differing == 0 else f'{differing} line(s) of the committed tables differ from this run'}"))
    return 1 if differing and "--check" in argv else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
