"""railwear: the wheelset/track plant of rail corrugation, from Python.

Scenarios (``scenario``), simulation runs equal bit for bit to what
``railwear simulate`` writes (``simulate``), the plant stepped from Python
with the device's current demand as an input (``Plant``, ``Run``), and the
E7 optimisation of the semi-active track (``optimise``), studies over
seeds and parameters run here or on a Dask cluster (``sweep``), the
flexible track's receptance (``receptance``) and corrugation growth over
many wheel passages (``grow``, ``growth_study``).

Everything is SI: time [s], position along the track xi [m], forces [N],
the abrasion rate w = -T eps [N], the wear number W [J/m], currents [A].
Every error of the Rust library is raised as a ``RailwearError``:
``InputError`` (also a ``ValueError``) for bad input, ``RunError`` (also a
``RuntimeError``) for a run that failed.
"""

from railwear._railwear import (
    InputError,
    Plant,
    RailwearError,
    Run,
    RunError,
    Scenario,
    Simulation,
    __version__,
    grow,
    growth_study,
    optimise,
    receptance,
    scenario,
    scenarios,
    simulate,
)
from railwear._sweep import sweep

__all__ = [
    "InputError",
    "Plant",
    "RailwearError",
    "Run",
    "RunError",
    "Scenario",
    "Simulation",
    "__version__",
    "grow",
    "growth_study",
    "optimise",
    "receptance",
    "scenario",
    "scenarios",
    "simulate",
    "sweep",
]
