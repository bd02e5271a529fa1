"""`railwear simulate --format npy` writes a NumPy structured array that
numpy reads in one call, with the CSV's column names and the very same
doubles (tolerance: none, the bits are compared), and that the Python
package's own arrays equal bit for bit."""

from __future__ import annotations

import numpy as np

import railwear
from conftest import assert_same_bits, cli_simulate, run_cli


def test_npy_time_series_equals_the_csv_and_the_python_arrays_bit_for_bit(cli, tmp_path):
    flags = ["--duration", "0.05"]
    columns, summary = cli_simulate(cli, tmp_path / "csv", "paper-e4", *flags)
    run_cli(cli, "simulate", "--scenario", "paper-e4", "--out", str(tmp_path / "npy"),
            "--format", "npy", *flags)
    a = np.load(tmp_path / "npy" / "timeseries.npy")
    assert a.ndim == 1 and len(a) == summary["samples"] == 751
    assert list(a.dtype.names) == list(columns)
    assert all(a.dtype[n] == np.dtype("<f8") for n in a.dtype.names)
    for name in a.dtype.names:
        assert_same_bits(a[name], columns[name], name)
    sim = railwear.simulate("paper-e4", duration=0.05)
    assert_same_bits(a["w"], sim["w"], "w against the Python package")
