"""Shared fixtures: the repository, the command-line binary the module is compared with."""
import json
import os
import pathlib
import subprocess

import pytest

SOURCE = pathlib.Path(os.environ.get("PIEZOTUNE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
DATA = SOURCE / "data"
SMALL_SPEC = SOURCE / "tests" / "docs" / "small_spec.json"  # one 10 Hz column, tuned in about a second


@pytest.fixture(scope="session")
def binary():
    path = os.environ.get("PIEZOTUNE_BIN")
    assert path and os.access(path, os.X_OK), "PIEZOTUNE_BIN must name the piezotune binary"
    return path


def run_cli(binary, *args, check=True):
    """Runs `piezotune args...`; returns (exit code, stdout, stderr)."""
    p = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode not in (0, 1):
        raise AssertionError("piezotune %s: exit %d: %s" % (" ".join(map(str, args)), p.returncode, p.stderr))
    return p.returncode, p.stdout, p.stderr


def cli_json(binary, *args):
    return json.loads(run_cli(binary, *args)[1])
