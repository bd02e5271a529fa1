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


@pytest.mark.parametrize("cls", [railwear.Plant, railwear.Run])
def test_stepping_refuses_a_flexible_track(cls) -> None:
    # Stepping wraps the lumped plant; it must not drop the flexible track
    # silently (it built the 8-state lumped plant for flexible-f2 before).
    with pytest.raises(railwear.InputError, match="flexible track"):
        cls("flexible-f2")
