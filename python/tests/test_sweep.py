"""railwear.sweep: the shipped test study on a real Dask cluster (a
LocalCluster of 2 worker processes on 127.0.0.1) gives the table of
`railwear sweep` byte for byte, and a worker killed mid-study loses no case.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

import railwear
from conftest import REPO, run_cli

distributed = pytest.importorskip("distributed")

STUDY = REPO / "studies" / "sweep-test.toml"


@pytest.fixture(scope="module")
def client():
    """Two worker processes, one thread each, on the loopback interface."""
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as c:
        yield c


def test_dask_local_and_command_line_tables_are_byte_identical(
    cli: Path, client, tmp_path: Path
) -> None:
    run_cli(cli, "sweep", "--study", str(STUDY), "--out", str(tmp_path / "cli"))
    expected = (tmp_path / "cli" / "table.csv").read_text()
    assert len(expected.splitlines()) == 13  # header + 12 cases
    assert railwear.sweep(STUDY) == expected
    assert railwear.sweep(STUDY, client=client) == expected


def test_a_worker_killed_mid_study_loses_no_case(client) -> None:
    # The test study on 10 seeds: 40 cases, long enough to kill a worker
    # while cases are still pending.
    text = STUDY.read_text().replace("list = [1, 2, 3]", "list = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]")
    assert text != STUDY.read_text()
    expected = railwear.sweep(text)
    cases, digest = railwear._railwear.sweep_cases(text)
    assert cases == 40
    keys = [f"railwear-case-{digest}-{i}" for i in range(cases)]

    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]

    # railwear.sweep(text, client=client) in a thread of this process, so
    # that the kill lands while it waits on its futures.
    import concurrent.futures

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        running = pool.submit(railwear.sweep, text, client)
        deadline = time.monotonic() + 120
        # Wait until the cluster has finished a few cases, then kill.
        while True:
            done = sum(
                1
                for k in keys
                if client.cluster.scheduler.tasks.get(k) is not None
                and client.cluster.scheduler.tasks[k].state == "memory"
            )
            if done >= 2:
                break
            assert time.monotonic() < deadline, "no case finished"
            time.sleep(0.01)
        os.kill(victim, signal.SIGKILL)
        assert done < cases, "the study finished before the kill: the test shows nothing"
        table = running.result(timeout=300)
    assert table == expected
    # The killed worker's process is gone (its nanny starts a new one).
    assert victim not in client.run(os.getpid).values()
