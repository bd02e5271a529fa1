"""The flexible track from Python: the modal formulation chosen by the
scenario's `formulation` key runs through `railwear.simulate` and agrees with
the full FE run (the Rust test `modal_formulation_agrees_with_the_full_fe_run`
in crates/sim/tests/flexible.rs measured 0.26 % on the window mean of |w|,
0.10 % on its RMS), and a bad cut-off is refused naming its key."""

from __future__ import annotations

import copy

import pytest

import railwear


def shortened(formulation: dict | None) -> dict:
    """`flexible-f2` on 16 bays for 50 ms, window 0.15-0.6 m."""
    params = copy.deepcopy(railwear.scenario("flexible-f2").params())
    track = params["model"]["track"]["flexible"]
    track["bays"] = 16
    if formulation is not None:
        track["formulation"] = formulation
    params["run"]["duration"] = 0.05
    params["run"]["window"] = [0.15, 0.6]
    return params


def test_modal_formulation_agrees_with_full_fe() -> None:
    # Tolerance 1 % on mean and RMS of |w|, as in the Rust test (about three
    # times what it measured); the states are the modal coordinates.
    fe = railwear.simulate(shortened(None), integrator="radau5", rtol=1e-6)
    modal = railwear.simulate(
        shortened({"kind": "modal", "cutoff": 4000.0}), integrator="dopri5", rtol=1e-6
    )
    assert modal.summary["flexible"]["modes"] > 20
    assert "modes" not in fe.summary["flexible"]
    for key in ("mean", "rms"):
        a = modal.summary["abrasion"][key]
        b = fe.summary["abrasion"][key]
        assert abs(a / b - 1.0) < 1e-2, (key, a, b)
    assert "w_c" in modal and len(modal["w_c"]) == len(fe["w_c"])


def test_bad_cutoff_is_refused_by_name() -> None:
    with pytest.raises(railwear.InputError, match="formulation.cutoff"):
        railwear.simulate(shortened({"kind": "modal", "cutoff": 10.0}), integrator="dopri5")


def with_external_devices(params: dict, sleepers: list[int]) -> dict:
    """`params` with F3's device, its demand an external input, at `sleepers`."""
    params = copy.deepcopy(params)
    f3 = railwear.scenario("flexible-f3").params()["model"]["track"]["flexible"]
    device = copy.deepcopy(f3["devices"][0]["device"])
    device["controller"] = {"law": "external"}
    params["model"]["track"]["flexible"]["devices"] = [{"sleepers": sleepers, "device": device}]
    return params


def test_stepping_the_flexible_plant_follows_simulate() -> None:
    # The same plant (full FE, placed and tabulated as `simulate` builds it)
    # stepped from Python with advance_to onto every 25th sample lands where
    # simulate's dense output interpolates, at Radau5 rtol 1e-8: measured
    # 2.9e-7 of P on N and 2.5e-8 of w_P on w_c (the two paths place their
    # steps differently); bounds 1e-6 and 2e-7, far below any physics.
    params = shortened(None)
    sim = railwear.simulate(params, integrator="radau5", rtol=1e-8)
    plant = railwear.Plant(params)
    assert len(plant.state_names) == plant.state_scales().size > 500
    run = plant.run(integrator="radau5", rtol=1e-8)
    n_idx, wc_idx = run.output_names.index("N"), run.output_names.index("w_c")
    times = sim.time
    load = params["model"]["wheelset"]["load"]
    w_p = abs(sim.summary["flexible"]["reference_deflection"])
    for k in range(0, len(times), 25):
        run.advance_to(float(times[k]))
        out = run.outputs
        assert abs(out[n_idx] - sim["N"][k]) < 1e-6 * load, k
        assert abs(out[wc_idx] - sim["w_c"][k]) < 2e-7 * w_p, k


def test_devices_at_sleepers_take_their_own_demand() -> None:
    # Three external devices: one demand set at one sleeper shows in that
    # device's i_des[j] only; a law returning one current per device drives
    # each; the same loop twice is bit-identical; the start must be t0 = 0.
    params = with_external_devices(shortened(None), [7, 8, 9])
    plant = railwear.Plant(params)
    assert plant.device_sleepers == [7, 8, 9]
    assert plant.input_names == ["i_des[7]", "i_des[8]", "i_des[9]"]
    run = plant.run(integrator="dopri5", rtol=1e-6)
    run.set_current_demand(1.5, device=8)
    assert run.current_demands == [0.0, 1.5, 0.0]
    run.advance_to(1e-3)
    i_des = [run[f"i_des[{j}]"] for j in (7, 8, 9)]
    assert i_des == [0.0, 1.5, 0.0]
    with pytest.raises(railwear.InputError, match="sleepers"):
        run.set_current_demand(1.0, device=6)
    with pytest.raises(railwear.InputError, match="current_demands"):
        _ = run.current_demand

    def skyhook(t, out, names=run.output_names):
        # Full current where the sleeper moves down, per device.
        return [2.0 if out[names.index(f"dz_s[{j}]")] < 0.0 else 0.0 for j in (7, 8, 9)]

    loops = []
    for _ in range(2):
        r = plant.run(integrator="dopri5", rtol=1e-6)
        loops.append(r.control(skyhook, 5e-4, 0.01))
    for name in ("N", "w_c", "F_act[8]"):
        assert (loops[0][name] == loops[1][name]).all(), name
    assert max(abs(f) for f in loops[0]["F_act[8]"]) > 0.0
    with pytest.raises(railwear.InputError, match="one per external device"):
        plant.run(integrator="dopri5").control(lambda t, out: [1.0, 2.0], 5e-4, 0.002)
    with pytest.raises(railwear.InputError, match="t0"):
        plant.run(t0=0.01)


def test_stepping_a_flexible_track_without_external_devices_refuses_a_demand() -> None:
    run = railwear.Plant(shortened(None)).run(integrator="dopri5")
    with pytest.raises(railwear.InputError, match="external"):
        run.set_current_demand(1.0)
