"""Type stubs of the extension module (see railwear/__init__.py)."""

import os
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

__version__: str

FloatArray = npt.NDArray[np.float64]

class RailwearError(Exception):
    """Base of every railwear error; the message is the Rust library's."""

class InputError(RailwearError, ValueError):
    """Bad input (unknown scenario, misspelt key, out-of-range setting, wrong-length array)."""

class RunError(RailwearError, RuntimeError):
    """A run that failed: the integrator gave up or the solution diverged."""

class Scenario:
    """A scenario: a model, how to run it and, for E7, what to optimise."""

    @property
    def name(self) -> str:
        """Short name, such as ``paper-e4``."""
    @property
    def description(self) -> str:
        """What the scenario is, in a sentence."""
    def params(self) -> dict[str, Any]:
        """Every parameter (SI units), as ``railwear params --format json`` prints it."""
    def to_toml(self) -> str:
        """The scenario as TOML text, as ``railwear params`` prints it."""
    def with_external_device(self, segment: int = 0) -> Scenario:
        """A copy with the estimated MR sleeper damper on ``segment``, its current demand an input."""
    def __eq__(self, other: object) -> bool: ...

def scenario(spec: Scenario | str | os.PathLike[str] | dict[str, Any]) -> Scenario:
    """A built-in scenario by name, TOML text, a TOML file, or a dict of parameters."""

def scenarios() -> list[str]:
    """The names of the built-in scenarios."""

class Simulation:
    """Sampled signals by name (numpy arrays) and what the run measured."""

    @property
    def time(self) -> FloatArray:
        """Sample times t [s]."""
    @property
    def distance(self) -> FloatArray:
        """Position along the track xi = v t [m]."""
    @property
    def names(self) -> list[str]:
        """Signal names (states, then outputs), in the CSV's order after ``t``."""
    @property
    def summary(self) -> dict[str, Any]:
        """The summary, as ``summary.json`` holds it."""
    def columns(self) -> dict[str, FloatArray]:
        """Every signal by name, ``t`` first."""
    def __getitem__(self, name: str) -> FloatArray: ...
    def __contains__(self, name: str) -> bool: ...
    def __len__(self) -> int: ...

def simulate(
    scenario: Scenario | str | os.PathLike[str] | dict[str, Any],
    integrator: str | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    dt: float | None = None,
    output_spacing: float | None = None,
    duration: float | None = None,
) -> Simulation:
    """Runs a scenario as ``railwear simulate`` does (rtol [-], atol [state units], dt [s],
    output_spacing [m], duration [s]); the GIL is released while it runs. A flexible-track
    scenario runs the flexible plant (full FE or modal); its signals leave out the track's states."""

def optimise(
    scenario: Scenario | str | os.PathLike[str] | dict[str, Any],
    evaluations: int | None = None,
) -> dict[str, Any]:
    """Experiment E7 as ``railwear optimise`` runs it; returns what ``optimum.json`` holds."""

def receptance(
    scenario: Scenario | str | os.PathLike[str] | dict[str, Any],
    at: str | float | Sequence[str | float] | None = None,
    f_min: float = 20.0,
    f_max: float = 3000.0,
    step: float = 2.0,
    damping: Literal["hysteretic", "viscous"] = "hysteretic",
    device_current: float = 0.0,
) -> list[dict[str, Any]]:
    """The flexible track's point receptance alpha(f) = w / F [m/N] as ``railwear receptance``
    computes it: per point ``point``, ``position`` [m], ``frequency`` [Hz] and complex ``alpha``
    [m/N]. Points: "midspan", "sleeper" or distances along the track [m] (default both)."""

def grow(
    study: str | os.PathLike[str],
    passive_only: bool = False,
    threads: int | None = None,
) -> dict[str, Any]:
    """Corrugation growth over many passages as ``railwear grow`` runs it: ``summary`` (what
    ``summary.json`` holds), ``x`` [m] and per track (passive, semi-active) ``passages``,
    ``levels`` [dB re 1 um] (initial row first), ``removed_mass`` [kg], ``corrugation_rms`` [m]
    per update and the final ``profile`` [m]."""

def growth_study(study: str | os.PathLike[str]) -> str:
    """A growth study's full TOML text (a shipped name, TOML text or a path)."""

class Plant:
    """The wheelset/track plant of MODEL.md built from a scenario's model: the
    lumped track, or the flexible track (TRACK.md; full FE or modal) when the
    model has ``[model.track.flexible]``. Its rail irregularity is tabulated
    over the scenario's run (the direct harmonic sum past its end; the same
    values to 1e-13 of the amplitude)."""

    def __init__(self, scenario: Scenario | str | os.PathLike[str] | dict[str, Any]) -> None: ...
    @property
    def state_names(self) -> list[str]: ...
    @property
    def output_names(self) -> list[str]: ...
    @property
    def input_names(self) -> list[str]: ...
    @property
    def device_sleepers(self) -> list[int]:
        """The sleepers j carrying a device on the flexible track (empty on the lumped one)."""
    @property
    def speed(self) -> float:
        """Vehicle speed v [m/s]."""
    def state_scales(self) -> FloatArray:
        """Typical magnitude of each state, in the states' units."""
    def equilibrium(self, t: float = 0.0) -> FloatArray:
        """The static equilibrium at time t [s] (RunError when Newton does not converge;
        on the flexible track only at t = 0)."""
    def outputs(self, t: float, y: npt.ArrayLike) -> FloatArray:
        """Every output at time t [s] and state y."""
    def stop_times(self, t0: float, t_end: float) -> list[float]:
        """Segment boundary (lumped) or rail node (flexible) crossings [s] in (t0, t_end]."""
    def run(
        self,
        integrator: str | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        dt: float | None = None,
        t0: float = 0.0,
        y0: npt.ArrayLike | None = None,
    ) -> Run:
        """A stepping run from the static equilibrium at t0 [s] (or from y0)."""

class Run:
    """An integrator run of a plant, driven step by step from Python.

    A run belongs to the thread that created it (the CVODE integrator it
    may hold is not thread-safe): use and drop it there; one dropped on
    another thread is leaked with a warning.
    """

    def __init__(
        self,
        scenario: Plant | Scenario | str | os.PathLike[str] | dict[str, Any],
        integrator: str | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        dt: float | None = None,
        t0: float = 0.0,
        y0: npt.ArrayLike | None = None,
    ) -> None: ...
    @property
    def t(self) -> float:
        """The run's time [s]."""
    @property
    def state(self) -> FloatArray: ...
    @property
    def state_names(self) -> list[str]: ...
    @property
    def outputs(self) -> FloatArray: ...
    @property
    def output_names(self) -> list[str]: ...
    @property
    def current_demand(self) -> float:
        """The held current demand i_des [A] (flexible track: of its one external device)."""
    @property
    def current_demands(self) -> list[float]:
        """The held demands i_des [A], one per external device (in input_names' order)."""
    def __getitem__(self, name: str) -> float: ...
    def advance_to(self, t: float) -> None:
        """Integrates to time t [s], landing on it exactly."""
    def set_current_demand(self, value: float, device: int | None = None) -> None:
        """Holds the current demand i_des [A] and restarts the integrator
        (flexible track: device is a sleeper j; None sets every external device)."""
    def statistics(self) -> dict[str, int]:
        """The integrator's work so far."""
    def control(
        self,
        law: Callable[[float, FloatArray], float | Sequence[float]],
        period: float,
        until: float,
        monitor: int = 1,
    ) -> Simulation:
        """A sampled control loop: law(t, outputs) -> current [A] every period [s] until ``until`` [s]."""

def sweep_cases(text: str) -> tuple[int, str]:
    """The number of cases of the study ``text`` (TOML) and its digest."""
def sweep_case(text: str, case: int) -> str:
    """Case ``case`` of the study ``text``, evaluated with the GIL released: its record (one JSON line)."""
def sweep_table(text: str, lines: list[str]) -> str:
    """The case-ordered table (CSV) of the records ``lines``; refuses missing or duplicated cases."""
def sweep_local(text: str, threads: int = 0) -> str:
    """Every case of the study ``text`` on ``threads`` threads (0: one per core): the table (CSV)."""
