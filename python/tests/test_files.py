"""model.json, gains.json and spec.json as objects and dicts, read by the library's readers."""
import json

import pytest

import piezotune as pt
from conftest import DATA, SMALL_SPEC, SOURCE, run_cli

BAD = SOURCE / "tests" / "bad_input" / "json"
# Files that read and are wrong only in use (the plant diverges under a step: `generate`).
VALID_TO_READ = {"model_diverges.json"}


@pytest.mark.parametrize("cls,path", [(pt.Model, DATA / "paper_model.json"),
                                      (pt.GainTable, DATA / "paper_table2.json"),
                                      (pt.Spec, DATA / "paper_spec.json")])
def test_dict_round_trip_and_write(cls, path, tmp_path):
    obj = cls.read(path)
    d = obj.to_dict()
    assert isinstance(d, dict) and d["schema"].startswith("piezotune.")
    again = cls.from_dict(d)
    assert again.to_dict() == d
    out = tmp_path / path.name
    obj.write(out)
    assert cls.read(out).to_dict() == d
    # What the library writes is what it reads: the file holds the dict.
    assert json.loads(out.read_text()) == d


def test_model_attributes():
    model = pt.Model.read(DATA / "paper_model.json")
    p = model.parameters
    assert p["a"] == pytest.approx(4.4209e-9) and p["U"] == 10
    assert model.name.endswith("paper_model.json") and len(model.sha256) == 64
    gains = pt.GainTable.read(DATA / "paper_table2.json")
    assert gains.columns == [c["name"] for c in gains.to_dict()["columns"]]
    assert gains.sample_time == pytest.approx(2e-4) and gains.complete


@pytest.mark.parametrize("bad", sorted(p for p in BAD.glob("*.json") if p.name not in VALID_TO_READ), ids=lambda p: p.name)
def test_bad_files_raise_the_command_lines_message(bad, binary):
    cls = {"model": pt.Model, "gains": pt.GainTable, "spec": pt.Spec}[bad.name.split("_")[0]]
    with pytest.raises(pt.InputError) as error:
        cls.read(bad)
    # The command line prints "piezotune <command>: error: <the same message>" and exits 2.
    flag = {"model": "--model", "gains": "--gains", "spec": "--spec"}[bad.name.split("_")[0]]
    args = {"--model": DATA / "paper_model.json", "--gains": DATA / "paper_table2.json",
            "--spec": DATA / "paper_spec.json"}
    args[flag] = bad
    code, _, stderr = run_cli(binary, "verify", *[x for kv in args.items() for x in kv], check=False)
    assert code == 2
    assert stderr.strip().splitlines()[-1] == "piezotune verify: error: " + str(error.value)
    assert isinstance(error.value, ValueError)


def test_a_bad_dict_names_the_field():
    d = pt.Model.read(DATA / "paper_model.json").to_dict()
    d["parameters"]["B"] = 0.01
    with pytest.raises(pt.InputError, match=r"^mine: /parameters.*B > \|C\|"):
        pt.Model.from_dict(d, "mine")
    with pytest.raises(pt.InputError, match="has no JSON form"):
        pt.Model.from_dict({"schema": object()})


def test_a_spec_dict_finds_its_baseline_in_folder():
    d = json.loads(SMALL_SPEC.read_text())
    model = pt.Model.read(DATA / "paper_model.json")
    lost = pt.Spec.from_dict(d, "small", folder="/")  # ../../data/paper_table2.json is not there
    with pytest.raises(pt.InputError, match="paper_table2.json"):
        pt.tune(lost, model)
    spec = pt.Spec.from_dict(d, "small", folder=SMALL_SPEC.parent)
    assert spec.columns == ["10Hz"] and pt.tune(spec, model).table is not None
