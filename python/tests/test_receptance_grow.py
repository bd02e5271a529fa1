"""`railwear.receptance` and `railwear.grow` against the command line.

Both run through the same library functions as `railwear receptance` and
`railwear grow` (`railwear_sim::receptance_track` with the model's
`receptance`; `GrowthStudy::run` and its `StudySummary`), so the results
must be equal bit for bit: the CSV's decimals are Rust's shortest
round-trip forms, which Python's float() reads back to the same doubles,
and summary.json's numbers likewise through json.loads.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import railwear

from conftest import assert_same_bits, run_cli


def read_receptance(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """`receptance.csv` by point: frequency, real and imaginary part."""
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[0] == "at", header
    out: dict[str, dict[str, list[float]]] = {}
    for line in lines[1:]:
        at, f, re, im, _mag, _phase = line.split(",")
        d = out.setdefault(at, {"frequency": [], "real": [], "imag": []})
        d["frequency"].append(float(f))
        d["real"].append(float(re))
        d["imag"].append(float(im))
    return {k: {n: np.array(v) for n, v in d.items()} for k, d in out.items()}


def test_receptance_equals_the_command_line(cli: Path, tmp_path: Path) -> None:
    grid = dict(f_min=600.0, f_max=1400.0, step=20.0)
    run_cli(
        cli, "receptance", "--scenario", "flexible-f1", "--at", "midspan,sleeper,5.1",
        "--from", "600", "--to", "1400", "--step", "20", "--out", str(tmp_path / "r"),
    )
    expected = read_receptance(tmp_path / "r" / "receptance.csv")
    curves = railwear.receptance("flexible-f1", at=["midspan", "sleeper", 5.1], **grid)
    assert [c["point"] for c in curves] == ["midspan", "sleeper", "5.1"]
    for c in curves:
        e = expected[c["point"]]
        assert c["alpha"].dtype == np.complex128
        assert_same_bits(c["frequency"], e["frequency"], f"{c['point']} frequency")
        assert_same_bits(c["alpha"].real, e["real"], f"{c['point']} real")
        assert_same_bits(c["alpha"].imag, e["imag"], f"{c['point']} imag")
    # The pinned-pinned peak over the mid-span (TRACK.md F1: 1067.8 Hz from
    # the exact periodic solution; the 24-bay track puts it within 3 %,
    # validation/README.md), and a receptance of the order of 1e-9 m/N.
    mid = curves[0]
    f_peak = mid["frequency"][np.argmax(np.abs(mid["alpha"]))]
    assert abs(f_peak / 1067.8 - 1.0) < 0.04, f_peak
    assert 1e-10 < np.abs(mid["alpha"]).max() < 1e-7


def test_receptance_with_devices_equals_the_command_line(cli: Path, tmp_path: Path) -> None:
    # flexible-f3's devices under the window's sleepers, held at 2 A (their
    # b_max): the CLI's --device-current and Python's device_current give
    # the same curve bit for bit, and the dampers lower the receptance
    # above the central sleeper near the sleeper resonance (20-200 Hz).
    grid = dict(f_min=20.0, f_max=200.0, step=5.0)
    run_cli(
        cli, "receptance", "--scenario", "flexible-f3", "--at", "sleeper,midspan", "--from", "20",
        "--to", "200", "--step", "5", "--device-current", "2", "--out", str(tmp_path / "r"),
    )
    expected = read_receptance(tmp_path / "r" / "receptance.csv")["sleeper"]
    held = railwear.receptance(
        "flexible-f3", at=["sleeper", "midspan"], device_current=2.0, **grid
    )[0]
    assert_same_bits(held["alpha"].real, expected["real"], "real")
    assert_same_bits(held["alpha"].imag, expected["imag"], "imag")
    off = railwear.receptance("flexible-f3", at="sleeper", **grid)[0]
    assert np.abs(held["alpha"]).max() < 0.9 * np.abs(off["alpha"]).max()


@pytest.mark.parametrize(
    ("kwargs", "says"),
    [
        (dict(scenario="paper-e4"), "no flexible track"),
        (dict(scenario="flexible-f1", at="kerb"), "kerb"),
        (dict(scenario="flexible-f1", at=[99.0]), "off the rail"),
        (dict(scenario="flexible-f1", f_min=0.0), "f_min"),
        (dict(scenario="flexible-f1", f_max=10.0), "f_max"),
        (dict(scenario="flexible-f1", step=-1.0), "step"),
        (dict(scenario="flexible-f1", damping="coulomb"), "damping"),
        (dict(scenario="flexible-f1", at=[]), "at is empty"),
        (dict(scenario="flexible-f3", device_current=-1.0), "device_current"),
    ],
)
def test_receptance_refuses_bad_input(kwargs: dict, says: str) -> None:
    with pytest.raises(railwear.InputError, match=says):
        railwear.receptance(**kwargs)


def test_grow_equals_the_command_line(cli: Path, tmp_path: Path) -> None:
    # growth-paper-quick: passive track, MCS for k_opt, semi-active track.
    run_cli(cli, "grow", "--scenario", "growth-paper-quick", "--out", str(tmp_path / "g"))
    expected = json.loads((tmp_path / "g" / "summary.json").read_text())
    out = railwear.grow("growth-paper-quick", threads=1)
    assert out["summary"] == expected
    assert list(out["tracks"]) == ["passive", "semi-active"]
    # The arrays agree with the CLI's streamed CSVs: levels (written with 4
    # decimals) and the removed mass per update (written with {:e}, exact).
    spectrum = (tmp_path / "g" / "spectrum.csv").read_text().splitlines()[1:]
    mass = (tmp_path / "g" / "removed_mass.csv").read_text().splitlines()[1:]
    for name, track in out["tracks"].items():
        rows = [r.split(",") for r in spectrum if r.startswith(name + ",")]
        levels = np.array([[float(v) for v in r[3:]] for r in rows])
        assert track["levels"].shape == levels.shape
        assert np.abs(track["levels"] - levels).max() <= 0.5e-4 + 1e-12
        assert_same_bits(track["passages"], np.array([float(r[2]) for r in rows]), "passages")
        removed = np.array([float(r.split(",")[3]) for r in mass if r.startswith(name + ",")])
        assert_same_bits(track["removed_mass"], removed, f"{name} removed mass")
        s = next(t for t in expected["tracks"] if t["track"] == name)
        assert track["levels"][-1].tolist() == s["final_levels_db"]
        assert track["profile"].shape == out["x"].shape


def test_grow_refuses_bad_input() -> None:
    with pytest.raises(railwear.InputError, match="growth-paper-quick"):
        railwear.grow("no-such-study")
    with pytest.raises(railwear.InputError, match="threads"):
        railwear.grow("growth-paper-quick", threads=0)
    text = railwear.growth_study("growth-paper-quick")
    assert railwear.growth_study(text) == text
    with pytest.raises(railwear.InputError, match="updatez"):
        railwear.grow(text.replace("updates = ", "updatez = "))
    with pytest.raises(railwear.InputError, match="growth.wear.coefficient"):
        railwear.grow(text.replace("coefficient = ", "coefficient = -"), passive_only=True)
