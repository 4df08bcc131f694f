"""simulate() and batch(): the library's one closed loop, against the command line."""
import math

import numpy as np
import pytest

import piezotune as pt
from conftest import DATA, cli_json

MODEL = DATA / "paper_model.json"
GAINS = DATA / "paper_table2.json"


@pytest.fixture(scope="module")
def model():
    return pt.Model.read(MODEL)


@pytest.fixture(scope="module")
def gains():
    return pt.GainTable.read(GAINS)


def same(a, b):
    """Metric values equal, NaN/None (not measured) included."""
    if a is None or b is None:
        return a is None and b is None
    return a == b or (math.isnan(a) and math.isnan(b))


def test_simulate_equals_the_command_line(model, gains, binary):
    trace, result = pt.simulate(model, gains, "10Hz", seed=3)
    cli = cli_json(binary, "simulate", "--model", MODEL, "--gains", GAINS, "--column", "10Hz", "--seed", 3,
                   "--quiet")
    assert result == cli["result"]  # bit-identical: JSON numbers are printed round-trip exact
    n = result["samples"]
    assert set(trace) == {"t", "xd", "x", "y", "x1_hat", "x2_hat", "x_dot", "x_dot_mean", "u_cmd",
                          "u_applied", "h", "theta_hat", "harmonic_p", "harmonic_q"}
    assert all(isinstance(v, np.ndarray) and v.shape == (n,) for v in trace.values())
    assert np.allclose(np.diff(trace["t"]), gains.sample_time)
    assert gains.saturation == gains.u_max == -gains.u_min
    assert gains.u_min <= np.min(trace["u_applied"]) and np.max(trace["u_applied"]) <= gains.u_max
    # The trace is the run the metrics describe: max |u_cmd| and its signed extremes from the arrays.
    assert np.max(np.abs(trace["u_cmd"])) == result["metrics"]["max_abs_u_cmd_V"]
    assert np.min(trace["u_cmd"]) == result["metrics"]["min_u_cmd_V"]
    assert np.max(trace["u_cmd"]) == result["metrics"]["max_u_cmd_V"]


def test_simulate_options(model, gains, binary):
    _, r = pt.simulate(model, gains, "1Hz", reference="step:height=2e-05", duration=0.05, noise_std=0.0,
                       quantization=0.0, delay=2, variant={"control_law": "lyapunov"})
    cli = cli_json(binary, "simulate", "--model", MODEL, "--gains", GAINS, "--column", "1Hz", "--reference",
                   "step:height=2e-05", "--duration", 0.05, "--noise-std", 0, "--quantization", 0, "--delay", 2,
                   "--variant", '{"control_law": "lyapunov"}', "--quiet")
    assert r == cli["result"] and r["samples"] == 250
    _, undelayed = pt.simulate(model, gains, "1Hz", reference="step:height=2e-05", duration=0.05, noise_std=0.0,
                               quantization=0.0, variant={"control_law": "lyapunov"})
    assert undelayed != r  # the delay reaches the loop
    with pytest.raises(pt.InputError, match="unknown plant parameter 'q'"):
        pt.simulate(model, gains, "1Hz", plant={"q": 1.0})
    with pytest.raises(pt.InputError, match="no column"):
        pt.simulate(model, gains, "7Hz")


def test_batch_is_simulate_for_every_plant(model, gains):
    rng = np.random.default_rng(7)
    n = 37  # not a multiple of any lane width
    nominal = model.parameters
    plants = {k: nominal[k] * (1 + rng.uniform(-0.1, 0.1, n)) for k in ("a", "b", "dp", "A")}
    seeds = np.arange(1, n + 1)
    delays = rng.integers(0, 2, n)
    # With sensor noise, so that each run's seed matters.
    runs = pt.batch(model, gains, "10Hz", plants=plants, seeds=seeds, delays=delays, duration=0.2, noise_std=2e-8)
    assert runs["max_error_percent"].shape == (n,) and runs["diverged"].dtype == bool
    for i in (0, 5, 17, 36):
        _, r = pt.simulate(model, gains, "10Hz", duration=0.2, seed=int(seeds[i]), delay=int(delays[i]),
                           noise_std=2e-8, plant={k: float(v[i]) for k, v in plants.items()})
        assert r["samples"] == runs["samples"][i] and r["diverged"] == runs["diverged"][i]
        for name, value in r["metrics"].items():
            got = float(runs[name][i])
            assert same(value, None if (math.isnan(got) or math.isinf(got)) else got), name


def test_an_amplifier_range_per_run(model, gains):
    """U_min and U_max set one end of the simulated amplifier's range; the command is clamped
    into it and the signed extremes and saturated share say where it went."""
    lows = np.array([-10.0, 0.0, -2.0, 1.0])
    runs = pt.batch(model, gains, "1Hz", plants={"U_min": lows, "U_max": 9.0}, duration=1.0)
    for i, low in enumerate(lows):
        trace, r = pt.simulate(model, gains, "1Hz", duration=1.0, plant={"U_min": float(low), "U_max": 9.0})
        assert low <= trace["u_applied"].min() and trace["u_applied"].max() <= 9.0
        assert r["metrics"]["min_u_cmd_V"] == runs["min_u_cmd_V"][i] == trace["u_cmd"].min()
        outside = np.mean((trace["u_cmd"] < low) | (trace["u_cmd"] > 9.0))
        assert r["metrics"]["saturated_fraction"] == runs["saturated_fraction"][i] == outside
    assert runs["saturated_fraction"][1] > runs["saturated_fraction"][0]  # a unipolar drive clips the troughs
    with pytest.raises(ValueError, match="U.min"):
        pt.simulate(model, gains, "1Hz", duration=0.1, plant={"U_min": 9.0, "U_max": 9.0})


def test_batch_is_bit_identical_for_any_threads_and_lanes(model, gains):
    n = 64
    plants = {"dp": np.linspace(0.9, 1.1, n) * model.parameters["dp"]}
    reference = pt.batch(model, gains, "30Hz", plants=plants, threads=1, lanes="scalar", duration=0.1)
    for threads, lanes in ((0, "auto"), (2, "auto"), (1, "sse2")):
        other = pt.batch(model, gains, "30Hz", plants=plants, threads=threads, lanes=lanes, duration=0.1)
        for name in reference:
            np.testing.assert_array_equal(other[name], reference[name], err_msg=name)


def test_batch_bad_input(model, gains):
    with pytest.raises(pt.InputError, match=r"plants\['b'\]: 3 values, the batch has 2"):
        pt.batch(model, gains, plants={"a": [4e-9, 5e-9], "b": [1e-6, 2e-6, 3e-6]})
    with pytest.raises(pt.InputError, match=r"^run 1: Scenario::plant\.a = -1"):
        pt.batch(model, gains, plants={"a": [4e-9, -1.0]})
    with pytest.raises(pt.InputError, match="lanes: 'avx1024'"):
        pt.batch(model, gains, lanes="avx1024")
    with pytest.raises(pt.InputError, match="delay"):
        pt.batch(model, gains, delays=[0, 65])


def test_the_example_script_runs(tmp_path):
    import os
    import subprocess
    import sys
    from conftest import SOURCE
    p = subprocess.run([sys.executable, str(SOURCE / "examples" / "plot_column.py"), "--out",
                        str(tmp_path / "c.png")], capture_output=True, text=True, env=dict(os.environ))
    assert p.returncode == 0, p.stderr
    assert "steady-state max error" in p.stdout and "over 256 plants" in p.stdout
    assert ("plot skipped" in p.stdout) != (tmp_path / "c.png").exists()


def test_batch_refuses_what_it_cannot_run_exactly(model, gains):
    with pytest.raises(pt.InputError, match=r"plants\['a'\]: an empty array"):
        pt.batch(model, gains, plants={"a": np.array([])})
    with pytest.raises(pt.InputError, match=r"delays: expected integers"):
        pt.batch(model, gains, delays=[1.7])
    with pytest.raises(pt.InputError, match=r"seeds: expected integers"):
        pt.batch(model, gains, seeds=[1.9, 1.0])
    with pytest.raises(pt.InputError, match=r"delays\[0\]: expected 0..64"):
        pt.batch(model, gains, delays=np.array([2 ** 32, 0], dtype=np.int64))
    with pytest.raises(pt.InputError, match=r"delays\[0\]: expected 0..64"):
        pt.batch(model, gains, delays=np.array([2 ** 63], dtype=np.uint64))
    with pytest.raises(pt.InputError, match=r"seeds\[1\] = -1"):
        pt.batch(model, gains, seeds=[1, -1])
    with pytest.raises(pt.InputError, match=r"plants\['a'\]: expected numbers"):
        pt.batch(model, gains, plants={"a": np.array(["x", "y"])})
    with pytest.raises(pt.InputError, match="1-D"):
        pt.batch(model, gains, plants={"a": np.ones((2, 2))})
    # The largest seed is a seed: unsigned arrays reach 2^64 - 1 as simulate() does.
    big = np.array([2 ** 64 - 1, 3], dtype=np.uint64)
    runs = pt.batch(model, gains, "1Hz", seeds=big, duration=0.02, noise_std=2e-8)
    _, r = pt.simulate(model, gains, "1Hz", seed=2 ** 64 - 1, duration=0.02, noise_std=2e-8)
    assert runs["max_abs_u_cmd_V"][0] == r["metrics"]["max_abs_u_cmd_V"]


def test_simulate_refuses_a_trace_too_long_to_hold(model, gains):
    with pytest.raises(pt.InputError, match="use batch"):
        pt.simulate(model, gains, "1Hz", duration=1e5)
