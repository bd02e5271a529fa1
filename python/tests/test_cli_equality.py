"""Every Python result equals the command line's bit for bit.

`railwear.simulate` and `railwear simulate` run the same library function
on the same scenario; the CSV holds shortest round-trip decimals, so the
arrays must match to the last bit (tolerance: none). `wall_time_s` is a
wall-clock time and the only field of the summary left out.
"""

from __future__ import annotations

import json

import pytest

import railwear
from conftest import assert_same_bits, cli_simulate, run_cli


def assert_simulation_matches(sim: railwear.Simulation, columns, summary) -> None:
    assert list(columns) == ["t", *sim.names]
    assert_same_bits(sim.time, columns["t"], "t")
    assert_same_bits(sim.distance, columns["xi"], "distance")
    for name in sim.names:
        assert_same_bits(sim[name], columns[name], name)
    ours = dict(sim.summary)
    theirs = dict(summary)
    ours.pop("wall_time_s")
    theirs.pop("wall_time_s")
    assert ours == theirs


# (scenario, Python keyword arguments, the same as command-line flags).
CASES = [
    # The paper's E4 as the command line runs it by default: 0.5 s, the
    # 5-7 m window, Dormand-Prince at rtol 1e-8.
    ("paper-e4", {}, []),
    ("paper-e3", {"rtol": 1e-6, "duration": 0.05}, ["--rtol", "1e-6", "--duration", "0.05"]),
    (
        "extended-e6",
        {"integrator": "rk4", "dt": 2e-5, "duration": 0.02, "output_spacing": 2e-3},
        ["--integrator", "rk4", "--dt", "2e-5", "--duration", "0.02", "--output-spacing", "2e-3"],
    ),
    (
        "paper-e4",
        {"integrator": "implicit-euler", "rtol": 1e-5, "duration": 0.02},
        ["--integrator", "implicit-euler", "--rtol", "1e-5", "--duration", "0.02"],
    ),
    (
        "paper-e7",
        {"integrator": "cvode", "rtol": 1e-6, "atol": 1e-9, "duration": 0.03},
        ["--integrator", "cvode", "--rtol", "1e-6", "--atol", "1e-9", "--duration", "0.03"],
    ),
]


@pytest.mark.parametrize(("name", "kwargs", "flags"), CASES)
def test_simulate_arrays_and_summary_equal_the_cli_bit_for_bit(cli, tmp_path, name, kwargs, flags):
    columns, summary = cli_simulate(cli, tmp_path, name, *flags)
    sim = railwear.simulate(name, **kwargs)
    assert len(sim) == len(columns["t"]) == summary["samples"]
    assert_simulation_matches(sim, columns, summary)


def test_simulate_from_a_toml_file_equals_the_cli(cli, tmp_path):
    # A scenario file of one's own: E4 with a stiffer contact and a short run.
    params = railwear.scenario("paper-e4").params()
    params["name"] = "my-e4"
    params["run"]["duration"] = 0.04
    params["run"]["window"] = [0.1, 0.5]
    toml = railwear.scenario(params).to_toml()
    path = tmp_path / "my.toml"
    path.write_text(toml)
    columns, summary = cli_simulate(cli, tmp_path / "out", str(path))
    for spec in (path, str(path), toml, params):
        assert_simulation_matches(railwear.simulate(spec), columns, summary)


def test_params_and_toml_equal_the_cli_params(cli):
    for name in ("paper-e7", "extended-e4"):
        s = railwear.scenario(name)
        assert s.params() == json.loads(run_cli(cli, "params", "--scenario", name, "--format", "json").stdout)
        assert s.to_toml() == run_cli(cli, "params", "--scenario", name).stdout
        # TOML text and the dict read back to the same scenario.
        assert railwear.scenario(s.to_toml()) == s
        assert railwear.scenario(s.params()) == s


def test_optimise_equals_the_cli_optimum(cli, tmp_path):
    # E7 on a short run (0.12 s, window 0.6-1.6 m) with 3 simulations of the
    # budget: the same MCS path, gains and comparison as the command line.
    params = railwear.scenario("paper-e7").params()
    params["run"]["duration"] = 0.12
    params["run"]["window"] = [0.6, 1.6]
    path = tmp_path / "e7.toml"
    path.write_text(railwear.scenario(params).to_toml())
    run_cli(cli, "optimise", "--scenario", str(path), "--evaluations", "3", "--out", str(tmp_path / "out"))
    theirs = json.loads((tmp_path / "out" / "optimum.json").read_text())
    ours = railwear.optimise(str(path), evaluations=3)
    assert ours == theirs
    assert ours["evaluations"] == len(ours["history"]) >= 1
