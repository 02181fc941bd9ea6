"""etsmc bench --scheduler: the (entry, task) pairs on a Dask cluster, the same atomic results
as local processes, so that --resume works across both."""

from __future__ import annotations

import sys

import pytest
from helpers import cli
from test_bench import _one_line_error, interrupt_after, tiny  # noqa: F401  (the fixture)

from etsmc.bench import runner

ENTRIES = ("--no-progress", "--controller", "kanayama", "--controller", "proposed_et",
           "--controller", "bench_runaway_mod:Runaway")


def test_the_scheduler_without_dask_is_refused_in_one_line(tiny, monkeypatch):  # noqa: F811
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    line = _one_line_error(cli("bench", "--out", tiny / "out", "--scheduler",
                               "tcp://127.0.0.1:8786", *ENTRIES))
    assert "--scheduler needs the Dask extra: pip install 'etsmc[dask]'" in line


@pytest.mark.slow
def test_a_dask_cluster_gives_the_local_leaderboard_and_resumes_a_local_run(tiny, monkeypatch):  # noqa: F811
    distributed = pytest.importorskip("dask.distributed")
    local, part = tiny / "local", tiny / "part"
    assert cli("bench", "--out", local, *ENTRIES).returncode == 0
    real = interrupt_after(5, monkeypatch)
    assert cli("bench", "--out", part, *ENTRIES).returncode == 130  # 5 of 12 done, locally
    monkeypatch.setattr(runner, "score", real)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        whole = tiny / "dask"
        proc = cli("bench", "--out", whole, "--scheduler", address, *ENTRIES)
        assert proc.returncode == 0, proc.stderr
        proc = cli("bench", "--out", part, "--resume", "--scheduler", address, *ENTRIES)
        assert proc.returncode == 0, proc.stderr
        assert "resuming: 5 of 12" in proc.stdout
    for name in ("leaderboard.md", "leaderboard.csv"):
        want = (local / name).read_text()
        assert (whole / name).read_text() == want
        assert (part / name).read_text() == want


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line(tiny):  # noqa: F811
    pytest.importorskip("dask.distributed")
    line = _one_line_error(cli("bench", "--out", tiny / "out", "--scheduler",
                               "tcp://127.0.0.1:9", *ENTRIES))
    assert "cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'" in line
