"""Bad input raises a railwear exception carrying the Rust message; it
never crashes the interpreter."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import railwear


def test_exceptions_are_value_and_runtime_errors():
    assert issubclass(railwear.InputError, railwear.RailwearError)
    assert issubclass(railwear.InputError, ValueError)
    assert issubclass(railwear.RunError, railwear.RailwearError)
    assert issubclass(railwear.RunError, RuntimeError)


def test_unknown_scenario_names_the_known_ones():
    with pytest.raises(railwear.InputError, match=r"unknown scenario `paper-e9`.*paper-e4"):
        railwear.scenario("paper-e9")


def test_missing_scenario_file_is_reported_as_a_file():
    with pytest.raises(railwear.InputError, match="cannot read the scenario file"):
        railwear.scenario("no/such/file.toml")


def test_misspelt_toml_key_is_named():
    toml = railwear.scenario("paper-e4").to_toml().replace("output_spacing", "output_spacings")
    with pytest.raises(railwear.InputError, match="output_spacings"):
        railwear.scenario(toml)


def test_misspelt_dict_key_is_named():
    params = railwear.scenario("paper").params()
    params["run"]["durration"] = 1.0
    with pytest.raises(railwear.InputError, match="durration"):
        railwear.scenario(params)


def test_model_parameter_out_of_range_names_its_key():
    params = railwear.scenario("paper").params()
    params["model"]["speed"] = -15.0
    with pytest.raises(railwear.InputError, match=r"\[model\].*speed"):
        railwear.scenario(params)


def test_not_json_data_is_refused():
    params = railwear.scenario("paper").params()
    params["run"]["duration"] = float("nan")
    with pytest.raises(railwear.InputError):
        railwear.scenario(params)
    with pytest.raises(railwear.InputError, match="not int"):
        railwear.scenario(3)


def test_bad_integrator_name_lists_the_methods():
    with pytest.raises(railwear.InputError, match=r"unknown integrator `rk45`.*dopri5"):
        railwear.simulate("paper-e4", integrator="rk45", duration=0.01)
    with pytest.raises(railwear.InputError, match="unknown integrator"):
        railwear.Run("paper", integrator="euler")


@pytest.mark.parametrize("key", ["rtol", "atol", "dt", "output_spacing", "duration"])
@pytest.mark.parametrize("value", [-1e-6, 0.0, float("nan"), float("inf")])
def test_non_positive_settings_are_refused(key, value):
    with pytest.raises(railwear.InputError, match=f"{key} = .* out of range"):
        railwear.simulate("paper-e4", **{key: value})


def test_fixed_step_rules_of_the_cli_apply():
    with pytest.raises(railwear.InputError, match="takes fixed steps"):
        railwear.simulate("paper-e4", integrator="rk4")
    with pytest.raises(railwear.InputError, match="always adapts its step"):
        railwear.simulate("paper-e4", integrator="cvode", dt=1e-5)


def test_a_diverging_run_is_a_run_error():
    # RK4 at 20 ms on the 300-500 Hz modes is far outside its stability
    # region (|lambda h| ~ 60 > 2.8): the state grows until the right-hand
    # side overflows or an output is no longer finite.
    with pytest.raises(railwear.RunError, match="integration failed|diverged"):
        railwear.simulate(
            "paper-e4", integrator="rk4", dt=0.02, output_spacing=0.3, duration=5.0
        )


def test_wrong_length_arrays_are_refused():
    plant = railwear.Plant("paper")
    n = len(plant.state_names)
    with pytest.raises(railwear.InputError, match=f"expected {n} values"):
        plant.outputs(0.0, np.zeros(n + 1))
    with pytest.raises(railwear.InputError, match=f"expected {n} values"):
        plant.run(y0=np.zeros(n - 1))
    with pytest.raises(TypeError):
        plant.outputs(0.0, np.zeros((2, n)))


def test_stepping_misuse_is_refused():
    run = railwear.Run("paper")
    with pytest.raises(railwear.InputError, match="no device with an external controller"):
        run.set_current_demand(1.0)
    run = railwear.Run(railwear.scenario("paper").with_external_device(0))
    run.advance_to(1e-3)
    with pytest.raises(railwear.InputError, match="expected a finite time >="):
        run.advance_to(0.5e-3)
    with pytest.raises(railwear.InputError, match="finite current"):
        run.set_current_demand(float("nan"))
    with pytest.raises(railwear.InputError, match="device 3"):
        run.set_current_demand(1.0, device=3)
    with pytest.raises(KeyError, match="no_such_output"):
        run["no_such_output"]
    with pytest.raises(railwear.InputError, match="must return a current"):
        run.control(lambda t, y: "one ampere", period=1e-3, until=2e-3)
    with pytest.raises(ZeroDivisionError):
        run.control(lambda t, y: 1 / 0, period=1e-3, until=3e-3)
    with pytest.raises(railwear.InputError, match="device segment"):
        railwear.scenario("paper").with_external_device(5)


def test_optimise_needs_an_optimise_table():
    with pytest.raises(railwear.InputError, match="no \\[optimise\\] table"):
        railwear.optimise("paper-e4")
    with pytest.raises(railwear.InputError, match="evaluations = 0"):
        railwear.optimise("paper-e7", evaluations=0)


def test_bad_input_never_crashes_the_interpreter():
    # In a child interpreter, so that a crash (abort, segfault) would show
    # as its exit status instead of killing the test run.
    code = """
import numpy as np, railwear
calls = [
    lambda: railwear.scenario("nope"),
    lambda: railwear.scenario("[run]\\nduration = 'long'\\n"),
    lambda: railwear.simulate("paper-e4", rtol=-1.0),
    lambda: railwear.simulate("paper-e4", integrator="x"),
    lambda: railwear.Plant("paper").outputs(0.0, np.zeros(3)),
    lambda: railwear.Run("paper", y0=np.zeros(1)),
    lambda: railwear.simulate("paper-e4", integrator="rk4", dt=0.02, output_spacing=0.3, duration=5.0),
]
for call in calls:
    try:
        call()
    except railwear.RailwearError as e:
        assert str(e), "an error without its message"
    else:
        raise SystemExit("no exception")
print("survived")
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "survived"
