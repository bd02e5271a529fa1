"""Studies over seeds and parameters: ``railwear.sweep``.

A study (a TOML file, as ``railwear sweep --study`` reads) is cut into
cases, each a pure function of the study and its id. ``sweep(study)`` runs
them on this machine's cores; ``sweep(study, client=client)`` submits one
task per case to a Dask cluster through a ``dask.distributed.Client``. Each
task calls the Rust core with the GIL released and returns the case's
record; the records are gathered and put in case order. Either way the
result is the table ``railwear sweep`` writes to ``table.csv``, byte for
byte. A worker lost mid-study loses no case: its tasks are pure, keyed by
the study's digest and the case id, and the scheduler runs them again
elsewhere.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from railwear import _railwear


def _text(study: str | os.PathLike[str]) -> str:
    """The study's TOML: the file ``study`` names, or ``study`` itself when
    it is TOML text (it has a line break)."""
    if isinstance(study, str) and "\n" in study:
        return study
    return Path(study).read_text()


def case(text: str, case_id: int) -> str:
    """Case ``case_id`` of the study ``text`` (TOML): its record, one line
    of JSON. What each Dask task runs."""
    return _railwear.sweep_case(text, case_id)


def sweep(
    study: str | os.PathLike[str], client: Any = None, threads: int = 0
) -> str:
    """Every case of ``study`` (a study file, or its TOML text): the
    case-ordered table (CSV text), byte for byte what ``railwear sweep``
    writes to ``table.csv``.

    Without ``client`` the cases run here, on ``threads`` threads (0: one
    per core). With a ``dask.distributed.Client``, one task per case is
    submitted to its cluster and the records are gathered; a case whose
    worker dies is rescheduled by Dask.

    Raises ``InputError`` for a study that does not parse or check, and
    ``RunError`` if the cases cannot run.
    """
    text = _text(study)
    cases, digest = _railwear.sweep_cases(text)
    if client is None:
        return _railwear.sweep_local(text, threads)
    keys = [f"railwear-case-{digest}-{i}" for i in range(cases)]
    futures = client.map(case, [text] * cases, list(range(cases)), key=keys, pure=False)
    lines = client.gather(futures)
    return _railwear.sweep_table(text, list(lines))
