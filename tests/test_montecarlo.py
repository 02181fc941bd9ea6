"""Monte Carlo: reproducibility across workers and chunking, resume after a kill, Dask."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from etsmc import load_scenario
from etsmc.montecarlo import MonteCarloError, read_table, run_montecarlo

SCENARIO = "mc_exp1_robustness"


def short():
    return load_scenario(SCENARIO).replace(**{"simulation.duration": 5.0,
                                              "metrics.steady_start": 2.5})


def table(out):
    return read_table(out / "runs.csv")


def test_same_seed_same_numbers_any_workers_and_chunking(tmp_path):
    sc = short()
    run_montecarlo(sc, 24, 7, tmp_path / "a", workers=1, chunk_size=24, progress=False,
                   log=lambda _: None)
    run_montecarlo(sc, 24, 7, tmp_path / "b", workers=2, chunk_size=5, progress=False,
                   log=lambda _: None)
    ha, a = table(tmp_path / "a")
    hb, b = table(tmp_path / "b")
    assert ha == hb and np.array_equal(a, b, equal_nan=True)
    assert list(a[:, 0]) == list(range(24))
    run_montecarlo(sc, 24, 8, tmp_path / "c", workers=1, progress=False, log=lambda _: None)
    assert not np.array_equal(a, table(tmp_path / "c")[1], equal_nan=True)  # the seed matters
    for name in ("summary.json", "summary.md", "histograms.png", "scatter.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0


def test_inputs_follow_the_declared_distributions(tmp_path):
    sc = short()
    run_montecarlo(sc, 40, 1, tmp_path, workers=1, progress=False, log=lambda _: None)
    header, t = table(tmp_path)
    col = {h: t[:, i] for i, h in enumerate(header)}
    r = np.hypot(col["robot.initial_pose.x"], col["robot.initial_pose.y"])
    assert np.all(r <= 2.0) and np.all(np.abs(col["robot.initial_pose.theta"]) <= np.pi)
    amp = col["disturbance.d1.sinusoids.0.amplitude"]
    assert np.all((amp >= 0) & (amp <= 0.4)) and amp.std() > 0.05


def test_resume_after_kill_equals_uninterrupted(tmp_path):
    runs, chunk = 600, 20  # 30 chunks of about 50 ms each: room to kill part-way
    full = tmp_path / "full"
    run_montecarlo(load_scenario(SCENARIO), runs, 3, full, workers=1, chunk_size=chunk,
                   progress=False, log=lambda _: None)
    part = tmp_path / "part"
    cmd = [sys.executable, "-m", "etsmc.cli", "montecarlo", SCENARIO, "--runs", str(runs),
           "--seed", "3", "--out", str(part), "--workers", "1", "--chunk-size", str(chunk),
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    chunks = part / "chunks"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if chunks.exists() and len(list(chunks.glob("chunk_*.csv"))) >= 2:
            break
        time.sleep(0.002)
    assert proc.poll() is None, "the run finished before it could be interrupted"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    written = len(list(chunks.glob("chunk_*.csv")))
    assert 2 <= written < runs // chunk and not (part / "runs.csv").exists()
    again = subprocess.run(cmd, capture_output=True, text=True)
    assert again.returncode == 2 and "--resume" in again.stderr  # refuses to overwrite
    done = subprocess.run([*cmd, "--resume"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "resuming" in done.stdout
    hf, f = table(full)
    hp, p = table(part)
    assert hf == hp and np.array_equal(f, p, equal_nan=True)


def test_resume_with_other_settings_refused(tmp_path):
    sc = short()
    run_montecarlo(sc, 6, 1, tmp_path, workers=1, progress=False, log=lambda _: None)
    with pytest.raises(MonteCarloError, match="different"):
        run_montecarlo(sc, 6, 2, tmp_path, workers=1, resume=True, progress=False)


@pytest.mark.parametrize("vary, fragment", [
    ([], "nothing to sample"),
    ([{"key": "controller.nope"}], "no such key"),
    ([{"key": "simulation.dt"}], "cannot vary"),
    ([{"key": "controller.k", "dist": "uniform", "low": -2.0, "high": -1.0}], "out of range"),
])
def test_bad_variations(tmp_path, vary, fragment):
    sc = load_scenario(SCENARIO).replace(**{"montecarlo.vary": vary})
    with pytest.raises(MonteCarloError, match=fragment):
        run_montecarlo(sc, 4, 0, tmp_path, workers=1, progress=False)


def test_dask_cluster_gives_the_local_numbers(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    sc = short()
    run_montecarlo(sc, 12, 5, tmp_path / "local", workers=1, chunk_size=4, progress=False,
                   log=lambda _: None)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        run_montecarlo(sc, 12, 5, tmp_path / "dask", scheduler=cluster.scheduler_address,
                       chunk_size=4, progress=False, log=lambda _: None)
    hl, loc = table(tmp_path / "local")
    hd, dsk = table(tmp_path / "dask")
    assert hl == hd and np.array_equal(loc, dsk, equal_nan=True)
