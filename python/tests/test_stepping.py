"""The plant stepped from Python: a 1 kHz acceleration-feedback loop in
Python against `examples/embedding.rs`, `Run.control` against the same loop
written out, and determinism."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading

import numpy as np
import pytest

import railwear
from conftest import assert_same_bits, cargo_build, profile_dir

# The constants of examples/embedding.rs.
CONTROL_PERIOD = 1e-3  # [s], a 1 kHz controller
MONITOR = 15  # monitoring samples per period (15 kHz: 1 mm at 15 m/s)
DURATION = 0.5  # [s]
WINDOW = (5.0, 7.0)  # [m]
GAIN = -100.0  # [kg]
RTOL = 1e-7


def feedback_current(device: dict, gain: float, acc: float, vel: float) -> float:
    """The example's `Law::AccelerationFeedback`, line for line: the
    current [A] whose damping gives the force gain * acc [N], if a damper
    can give it (it only resists the motion)."""
    force = gain * acc
    if force * vel <= 0.0:
        return 0.0
    b = force / vel
    fraction = (b - device["damping_min"]) / (device["damping_max"] - device["damping_min"])
    return device["current_max"] * min(max(fraction, 0.0), 1.0)


def embedding_loop(gain: float | None) -> dict:
    """The example's `run` in Python: outputs at each control sample, the
    law's demand held to the next (restarting the integrator), the abrasion
    rate watched at 15 kHz in the window. `gain=None` is the passive law."""
    scenario = railwear.scenario("paper").with_external_device(0)
    device = scenario.params()["model"]["track"]["segments"][0]["device"]
    run = railwear.Run(scenario, integrator="dopri5", rtol=RTOL)
    names = run.output_names
    xi, w, acc, vel = (names.index(n) for n in ("xi", "w", "ddz_t", "dz_t"))
    monitor_dt = CONTROL_PERIOD / MONITOR
    periods = round(DURATION / CONTROL_PERIOD)
    window = []
    max_current = 0.0
    for k in range(periods):
        t = (k * MONITOR) * monitor_dt
        assert run.t == t
        out = run.outputs
        demand = 0.0 if gain is None else feedback_current(device, gain, out[acc], out[vel])
        max_current = max(max_current, demand)
        run.set_current_demand(demand)
        for j in range(1, MONITOR + 1):
            run.advance_to((k * MONITOR + j) * monitor_dt)
            out = run.outputs
            if WINDOW[0] <= out[xi] <= WINDOW[1]:
                window.append(out[w])
    # WindowAccumulator's statistics, summed in the same order.
    sum_abs = sum_sq = max_abs = 0.0
    for v in window:
        sum_abs += abs(v)
        sum_sq += v * v
        max_abs = max(max_abs, abs(v))
    n = len(window)
    stats = run.statistics()
    return {
        "mean": sum_abs / n,
        "max": max_abs,
        "rms": (sum_sq / n) ** 0.5,
        "max_current": max_current,
        "steps": stats["steps"],
        "restarts": stats["restarts"],
        "samples": n,
    }


ROW = re.compile(
    r"^\s+(?P<name>.+?)\s+\|w\| mean\s+(?P<mean>\S+) N\s+max\s+(?P<max>\S+) N\s+"
    r"rms\s+(?P<rms>\S+) N\s+max i (?P<max_current>\S+) A\s+(?P<steps>\d+) steps, "
    r"(?P<restarts>\d+) restarts$"
)


@pytest.fixture(scope="module")
def embedding_output() -> dict[str, dict[str, str]]:
    """The rows of the window table that `cargo run --example embedding` prints."""
    example = os.environ.get("RAILWEAR_EMBEDDING_EXAMPLE")
    if not example:
        cargo_build()
        example = str(profile_dir() / "examples" / "embedding")
    text = subprocess.run(
        [example],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    rows = {m["name"]: m.groupdict() for m in map(ROW.match, text.splitlines()) if m}
    samples = re.search(r"window 5-7 m \((\d+) samples\)", text)
    assert samples, text
    for r in rows.values():
        r["samples"] = samples[1]
    assert set(rows) >= {"passive (i = 0)", "sampled 1 kHz"}, text
    return rows


@pytest.mark.parametrize(("row", "gain"), [("sampled 1 kHz", GAIN), ("passive (i = 0)", None)])
def test_python_feedback_loop_at_1khz_matches_the_embedding_example(embedding_output, row, gain):
    # The same integrator calls in the same order with the same arithmetic:
    # the step and restart counts must agree exactly, and the statistics to
    # every digit the example prints (4 decimals of N, 3 of A): the printed
    # precision is the only tolerance.
    expected = embedding_output[row]
    got = embedding_loop(gain)
    assert got["steps"] == int(expected["steps"])
    assert got["restarts"] == int(expected["restarts"])
    assert got["samples"] == int(expected["samples"])
    for key in ("mean", "max", "rms"):
        assert f"{got[key]:.4f}" == expected[key], key
    assert f"{got['max_current']:.3f}" == expected["max_current"]


def sampled_feedback(device: dict, names: list[str]):
    acc, vel = names.index("ddz_t"), names.index("dz_t")
    return lambda t, out: feedback_current(device, GAIN, out[acc], out[vel])


def test_control_loop_equals_the_loop_written_out():
    scenario = railwear.scenario("paper").with_external_device(0)
    device = scenario.params()["model"]["track"]["segments"][0]["device"]
    run = railwear.Run(scenario, rtol=RTOL)
    law = sampled_feedback(device, run.output_names)
    sim = run.control(law, period=CONTROL_PERIOD, until=0.03, monitor=MONITOR)

    manual = railwear.Run(scenario, rtol=RTOL)
    rows = [manual.outputs]
    dt = CONTROL_PERIOD / MONITOR
    for k in range(30):
        manual.set_current_demand(law(manual.t, manual.outputs))
        for j in range(1, MONITOR + 1):
            manual.advance_to((k * MONITOR + j) * dt)
            rows.append(manual.outputs)
    rows = np.array(rows)
    assert len(sim) == 30 * MONITOR + 1
    assert_same_bits(sim.time, np.arange(len(sim)) * dt, "t")
    for i, name in enumerate(sim.names):
        assert_same_bits(sim[name], rows[:, i], name)
    assert sim.summary == manual.statistics()
    # The device did act: the demand left zero somewhere.
    assert sim["i_des"].max() > 0.0


def test_runs_are_deterministic():
    a = railwear.simulate("paper-e6", duration=0.05)
    b = railwear.simulate("paper-e6", duration=0.05)
    for name in ("t", *a.names):
        assert_same_bits(a[name], b[name], name)
    sa, sb = dict(a.summary), dict(b.summary)
    sa.pop("wall_time_s")
    sb.pop("wall_time_s")
    assert sa == sb
    scenario = railwear.scenario("paper").with_external_device(0)
    device = scenario.params()["model"]["track"]["segments"][0]["device"]
    loops = []
    for _ in range(2):
        run = railwear.Run(scenario, integrator="implicit-euler", rtol=1e-5)
        loops.append(run.control(sampled_feedback(device, run.output_names), 1e-3, 0.01, 3))
    for name in loops[0].names:
        assert_same_bits(loops[0][name], loops[1][name], name)


def test_stepping_starts_at_the_static_equilibrium():
    plant = railwear.Plant("paper-e4")
    run = plant.run()
    assert run.t == 0.0
    assert_same_bits(run.state, plant.equilibrium(0.0), "state at t0")
    assert_same_bits(run.outputs, plant.outputs(0.0, run.state), "outputs at t0")
    # Near rest: the velocities are Newton's round-off (residual < 1e-13),
    # far below their typical magnitudes.
    scales = plant.state_scales()
    for name, v, scale in zip(run.state_names, run.state, scales):
        if name.startswith("d"):
            assert abs(v) < 1e-9 * scale, name
    # An output by name is the array's entry.
    assert run["N"] == run.outputs[run.output_names.index("N")]


def test_plant_run_takes_the_keywords_of_run():
    # plant.run(**options) is railwear.Run(plant, **options): the same
    # integrator settings give the same steps, bit for bit.
    plant = railwear.Plant("paper-e4")
    a = plant.run(integrator="dopri5", rtol=1e-7, t0=0.01)
    b = railwear.Run(plant, integrator="dopri5", rtol=1e-7, t0=0.01)
    for run in (a, b):
        run.advance_to(0.02)
    assert a.t == b.t == 0.02
    assert_same_bits(a.state, b.state, "state at 0.02 s")
    with pytest.raises(TypeError, match="rtl"):
        plant.run(rtl=1e-6)


def test_simulate_releases_the_gil():
    # With a switch interval far longer than the run, a thread holding the
    # GIL is never made to hand it over: the waiting main thread gets to run
    # before the simulation ends only if the simulation releases the GIL.
    started, done = threading.Event(), threading.Event()

    def work():
        started.set()
        railwear.simulate("paper-e4", duration=0.2)
        done.set()

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        worker = threading.Thread(target=work)
        worker.start()
        started.wait()
        ran_during_the_run = not done.is_set()
        worker.join()
    finally:
        sys.setswitchinterval(interval)
    assert ran_during_the_run
