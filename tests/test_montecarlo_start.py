"""Monte Carlo workers start by ``spawn`` (portable) and give the numbers that ``fork`` gave."""

import multiprocessing

import numpy as np
import pytest

from etsmc import load_scenario, montecarlo
from etsmc.montecarlo import read_table, run_montecarlo


def _short():
    return load_scenario("mc_exp1_robustness").replace(**{"simulation.duration": 3.0,
                                                          "metrics.steady_start": 1.5})


def _study(out, workers, method, monkeypatch):
    monkeypatch.setattr(montecarlo, "START_METHOD", method)
    run_montecarlo(_short(), 12, 5, out, workers=workers, chunk_size=4, progress=False,
                   log=lambda _: None)
    return read_table(out / "runs.csv")


def test_workers_start_by_spawn_by_default():
    assert montecarlo.START_METHOD == "spawn"
    assert "spawn" in multiprocessing.get_all_start_methods()


@pytest.mark.slow
def test_spawned_workers_give_the_numbers_of_forked_and_serial_runs(tmp_path, monkeypatch):
    serial = _study(tmp_path / "serial", 1, "spawn", monkeypatch)
    spawned = _study(tmp_path / "spawn", 2, "spawn", monkeypatch)
    assert serial[0] == spawned[0]
    assert np.array_equal(serial[1], spawned[1], equal_nan=True)
    assert list(spawned[1][:, 0]) == list(range(12))
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform: nothing older to compare with")
    forked = _study(tmp_path / "fork", 2, "fork", monkeypatch)
    assert np.array_equal(forked[1], spawned[1], equal_nan=True)
    assert (tmp_path / "fork" / "runs.csv").read_bytes() == (tmp_path / "spawn" / "runs.csv").read_bytes()
