"""Monte Carlo: reproducibility across workers and chunking, resume after a kill or Ctrl-C,
variations checked over their whole support, Dask."""

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from etsmc import ScenarioError, load_scenario
from etsmc.montecarlo import (
    MonteCarloError,
    MonteCarloInterrupted,
    read_table,
    run_montecarlo,
)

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


@pytest.mark.slow
def test_resume_after_kill_equals_uninterrupted(tmp_path):
    runs, chunk = 1200, 20  # 60 chunks of about 26 ms each: room to kill part-way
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


def test_no_variation_nothing_to_sample(tmp_path):
    sc = load_scenario(SCENARIO).replace(**{"montecarlo.vary": []})
    with pytest.raises(MonteCarloError, match="nothing to sample"):
        run_montecarlo(sc, 4, 0, tmp_path, workers=1, progress=False)
    assert not (tmp_path / "manifest.json").exists()


@pytest.mark.parametrize("vary, fragment", [
    ({"key": "controller.nope"}, "montecarlo.vary.0.key = 'controller.nope': no such key"),
    ({"key": "simulation.dt"}, "'simulation.dt': the reference, the simulation grid, the metric "
                               "definitions, the study and component kinds cannot vary"),
    ({"key": "metrics.steady_start"}, "the metric definitions"),  # every run is scored alike
    ({"key": "controller.kind"}, "cannot vary"),
    ({"key": "channel.delay_steps"}, "an integer: only real-valued keys can vary"),
    ({"key": "controller.switching"}, "not a number"),  # a choice of names
    ({"key": "disturbance.d1.sinusoids.3.amplitude"}, "no such key in the scenario "
                                                       "(disturbance.d1.sinusoids has 1 item(s))"),
    # the whole support, both ends
    ({"key": "controller.k", "low": -2.0, "high": -1.0},
     "'controller.k': uniform on [-2, -1] gives values in [-2, -1], leaving k > 0"),
    ({"key": "surface.xi", "low": 0.5, "high": 1.5},
     "uniform on [0.5, 1.5] gives values in [0.5, 1.5], leaving 0 < xi < 1"),
    ({"key": "surface.xi", "low": 0.0, "high": 0.5}, "leaving 0 < xi < 1"),  # the low end
    ({"key": "controller.k", "mode": "scale", "dist": "loguniform", "low": 0.5, "high": 2.0,
      "std": 1.0}, None),  # valid: [0.5, 2] times k = 1
    ({"key": "surface.xi", "mode": "scale", "low": 0.5, "high": 2.5},
     "uniform on [0.5, 2.5] times the nominal 0.5 gives values in [0.25, 1.25], leaving "
     "0 < xi < 1"),
    ({"key": "surface.xi", "mode": "offset", "low": -0.6, "high": 0.1},
     "uniform on [-0.6, 0.1] plus the nominal 0.5 gives values in [-0.1, 0.6]"),
    ({"key": "observer.mu3.1", "low": 0.5, "high": 1.0}, "leaving 0 < mu3 < 1"),
    # normal: unbounded unless truncated
    ({"key": "surface.xi", "dist": "normal", "mean": 0.5, "std": 0.1},
     "normal(mean 0.5, std 0.1) is unbounded ([-inf, inf]) but surface.xi must satisfy "
     "0 < xi < 1; give low/high to truncate it"),
    ({"key": "controller.k", "dist": "normal", "mean": 1.0, "std": 0.1, "low": 0.5}, None),
    ({"key": "controller.k", "dist": "normal", "mean": 1.0, "std": 0.1, "high": 2.0},
     "normal(mean 1, std 0.1) truncated to [-inf, 2] is unbounded"),
    ({"key": "robot.initial_pose.2", "dist": "normal", "mean": 0.0, "std": 1.0}, None),
    ({"key": "robot.initial_pose", "dist": "disc_pose", "radius": 1.0, "low": 0.0,
      "high": "inf"}, "montecarlo.vary.0.high must be a number"),
])
def test_variations_checked_over_their_whole_support_at_load(vary, fragment):
    base = load_scenario(SCENARIO)
    if fragment is None:
        assert base.replace(**{"montecarlo.vary": [vary]}).montecarlo.vary[0].key == vary["key"]
        return
    with pytest.raises(ScenarioError) as info:
        base.replace(**{"montecarlo.vary": [vary]})
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_truncated_normal_draws_stay_within_bounds(tmp_path):
    sc = short().replace(**{"montecarlo.vary": [
        {"key": "surface.xi", "dist": "normal", "mean": 0.5, "std": 0.3, "low": 0.2,
         "high": 0.8}]})
    run_montecarlo(sc, 60, 2, tmp_path, workers=1, progress=False, log=lambda _: None)
    header, t = table(tmp_path)
    xi = t[:, header.index("surface.xi")]
    assert np.all((xi >= 0.2) & (xi <= 0.8)) and xi.std() > 0.1
    assert np.any(xi < 0.3) and np.any(xi > 0.7)  # both tails reached, not clipped to the mean


def _workers(pid):
    """Child processes of ``pid`` but the resource tracker that the spawn start method adds."""
    return [c for c in _children(pid)
            if b"resource_tracker" not in Path(f"/proc/{c}/cmdline").read_bytes()]


def _children(pid):
    """Process ids whose parent is ``pid`` (Linux /proc)."""
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            with contextlib.suppress(OSError, IndexError, ValueError):
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    kids.append(int(d.name))
    return kids


def _ctrl_c_default() -> None:
    """In the child: Ctrl-C's default disposition (a shell's background job inherits it ignored,
    and Python then installs no KeyboardInterrupt handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_stops_promptly_keeps_chunks_and_leaves_no_worker(tmp_path):
    runs, chunk = 3000, 15  # 200 chunks of about 20 ms each over 2 workers: about 2 s
    out = tmp_path / "part"
    cmd = [sys.executable, "-m", "etsmc.cli", "montecarlo", SCENARIO, "--runs", str(runs),
           "--seed", "4", "--out", str(out), "--workers", "2", "--chunk-size", str(chunk),
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_ctrl_c_default)
    chunks = out / "chunks"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if chunks.exists() and len(list(chunks.glob("chunk_*.csv"))) >= 2:
            break
        time.sleep(0.002)
    assert proc.poll() is None, "the study finished before it could be interrupted"
    children = _children(proc.pid)
    workers = _workers(proc.pid)
    assert len(workers) == 2
    t0 = time.time()
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C does: the whole process group
    _, err = proc.communicate(timeout=30)
    elapsed = time.time() - t0
    assert elapsed < 5.0, f"took {elapsed:.1f} s to stop"
    assert proc.returncode != 0 and "Traceback" not in err
    errors = [line for line in err.splitlines() if not line.startswith("warning: ")]
    assert len(errors) == 1, err
    written = len(list(chunks.glob("chunk_*.csv")))
    assert errors[0] == (f"etsmc: error: {out}: interrupted after {written * chunk} of {runs} "
                         f"runs (kept in {chunks}); rerun with --resume to finish")
    assert 2 <= written < runs // chunk and not (out / "runs.csv").exists()
    assert not list(chunks.glob("*.tmp")) and not list(chunks.glob(".*"))
    time.sleep(0.1)
    assert [pid for pid in workers if Path(f"/proc/{pid}").exists()] == []
    alive = lambda: [pid for pid in children if Path(f"/proc/{pid}").exists()
                     and "Z" not in (Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1][:3])]
    deadline = time.time() + 5.0  # the resource tracker ends when it reads its parent's exit
    while alive() and time.time() < deadline:
        time.sleep(0.05)
    assert alive() == []
    done = subprocess.run([*cmd, "--resume"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    full = tmp_path / "full"
    run_montecarlo(load_scenario(SCENARIO), runs, 4, full, workers=1, chunk_size=chunk,
                   progress=False, log=lambda _: None)
    hf, f = table(full)
    hp, p = table(out)
    assert hf == hp and np.array_equal(f, p, equal_nan=True)


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_with_a_killed_parent(tmp_path):
    """SIGKILL leaves the study no chance to clean up: the kernel stops the workers."""
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "etsmc.cli", "montecarlo", SCENARIO, "--runs", "1000",
           "--out", str(out), "--workers", "2", "--chunk-size", "20", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if (out / "chunks").exists() and any((out / "chunks").glob("chunk_*.csv")):
            break
        time.sleep(0.002)
    children, workers = _children(proc.pid), _workers(proc.pid)
    assert proc.poll() is None and len(workers) == 2
    workers = children  # the resource tracker must not outlive its parent either
    proc.kill()  # the parent only, not its process group
    proc.wait()
    deadline = time.time() + 5
    while time.time() < deadline and any(Path(f"/proc/{pid}").exists() for pid in workers):
        time.sleep(0.01)
    alive = [pid for pid in workers if Path(f"/proc/{pid}").exists()]
    for pid in alive:  # do not leave them behind if the test fails
        os.kill(pid, signal.SIGKILL)
    assert alive == []


def test_interrupt_in_process_raises_and_keeps_chunks(tmp_path, monkeypatch):
    import etsmc.montecarlo as mc

    real, calls = mc.run_chunk, []

    def interrupted_third(*args):
        calls.append(args)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(mc, "run_chunk", interrupted_third)
    sc = short()
    with pytest.raises(MonteCarloInterrupted, match=r"interrupted after 8 of 20 runs"):
        run_montecarlo(sc, 20, 1, tmp_path, workers=1, chunk_size=4, progress=False,
                       log=lambda _: None)
    assert len(list((tmp_path / "chunks").glob("chunk_*.csv"))) == 2
    monkeypatch.setattr(mc, "run_chunk", real)
    run_montecarlo(sc, 20, 1, tmp_path, workers=1, chunk_size=4, resume=True, progress=False,
                   log=lambda _: None)
    assert list(table(tmp_path)[1][:, 0]) == list(range(20))


@pytest.mark.slow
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


def test_batch_judges_degraded_runs_as_a_single_run_does(tmp_path):
    """A finished run whose tracking broke down is degraded in the batch (status 4, never a
    success) exactly when ``etsmc.simulate`` calls the same run degraded."""
    import warnings

    import etsmc
    from etsmc.montecarlo import STATUS_DEGRADED, _listify, run_batch, sample

    sc = etsmc.parse_scenario("""
name = "line_mc"
[simulation]
duration = 30.0
[reference]
kind = "line"
speed = 0.7
[metrics]
steady_start = 20.0
[montecarlo]
[[montecarlo.vary]]
key = "robot.initial_pose"
dist = "disc_pose"
radius = 0.3
low = -0.2
high = 0.2
""")
    _, out = run_batch(sc.model_dump_json(), 0, 8, 5)
    base = _listify(sc.model_dump(mode="json"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for run in range(8):
            data, _ = sample(sc, base, run, 5)
            single = etsmc.simulate(etsmc.Scenario.model_validate(data))
            assert (out[run, 0] == STATUS_DEGRADED) == (single.status == "degraded"), run
            if out[run, 0] == STATUS_DEGRADED:
                assert out[run, 1] == 0.0
    assert np.any(out[:, 0] == STATUS_DEGRADED)  # E_y is not controlled on a line


def test_batch_judges_each_run_by_its_own_surface():
    """Remark 8's set is the run's own: a study varying ``xi`` around a robot 4 cm off a line
    (whose ``E_y`` stays uncontrolled) has runs degraded exactly where ``xi`` is below the error,
    as ``etsmc.simulate`` says run by run (the nominal ``xi`` of 0.5 would call them all fine)."""
    import warnings

    import etsmc
    from etsmc.montecarlo import STATUS_DEGRADED, _listify, run_batch, sample

    sc = etsmc.parse_scenario("""
name = "line_xi"
[simulation]
duration = 20.0
[robot]
initial_pose = [0.0, 0.04, 0.0]
[reference]
kind = "line"
speed = 0.7
[metrics]
steady_start = 10.0
[montecarlo]
[[montecarlo.vary]]
key = "surface.xi"
dist = "uniform"
low = 0.01
high = 0.08
""")
    inputs, out = run_batch(sc.model_dump_json(), 0, 10, 2)
    base = _listify(sc.model_dump(mode="json"))
    degraded = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for run in range(10):
            single = etsmc.simulate(etsmc.Scenario.model_validate(sample(sc, base, run, 2)[0]))
            assert (out[run, 0] == STATUS_DEGRADED) == (single.status == "degraded"), run
            degraded.append(single.status == "degraded")
    assert any(degraded) and not all(degraded)
    assert all(d == (x < 0.04) for d, (x,) in zip(degraded, inputs, strict=True))


def test_resume_names_the_settings_that_differ(tmp_path):
    sc = short()
    quiet = {"workers": 1, "progress": False, "log": lambda _: None}
    run_montecarlo(sc, 6, 1, tmp_path, chunk_size=3, **quiet)
    for kwargs, text in (({"runs": 6, "seed": 2}, "a different seed (1 there, 2 here)"),
                         ({"runs": 8, "seed": 1}, "a different number of runs (6 there, 8 here)"),
                         ({"runs": 6, "seed": 1, "chunk_size": 2},
                          "a different chunk size (3 there, 2 here)"),
                         ({"runs": 7, "seed": 0}, "a different number of runs (6 there, 7 here) "
                                                  "and seed (1 there, 0 here)")):
        kwargs.setdefault("chunk_size", 3)
        with pytest.raises(MonteCarloError) as err:
            run_montecarlo(sc, out=tmp_path, resume=True, **kwargs, **quiet)
        assert str(err.value) == f"{tmp_path}: --resume with {text} than the study there"
    other = sc.replace(**{"simulation.duration": 4.0})
    with pytest.raises(MonteCarloError, match=r"a different scenario than the study there$"):
        run_montecarlo(other, 6, 1, tmp_path, chunk_size=3, resume=True, **quiet)


def test_a_finished_study_is_said_finished_not_to_be_resumed(tmp_path):
    sc = short()
    quiet = {"workers": 1, "progress": False, "log": lambda _: None}
    run_montecarlo(sc, 4, 1, tmp_path, chunk_size=2, **quiet)
    with pytest.raises(MonteCarloError) as err:
        run_montecarlo(sc, 4, 1, tmp_path, chunk_size=2, **quiet)
    assert str(err.value) == (f"{tmp_path}: holds a finished Monte Carlo study (4 runs, seed 1); "
                              "choose another --out")
    (tmp_path / "chunks" / "chunk_00001.csv").unlink()  # as if stopped before its last chunk
    with pytest.raises(MonteCarloError, match="unfinished Monte Carlo study; pass --resume"):
        run_montecarlo(sc, 4, 1, tmp_path, chunk_size=2, **quiet)


def test_resume_of_a_missing_or_empty_folder_says_it_starts_a_new_study(tmp_path):
    notes = []
    run_montecarlo(short(), 2, 1, tmp_path / "empty", workers=1, resume=True, progress=False,
                   log=lambda _: None, note=notes.append)
    assert notes == [f"{tmp_path / 'empty'}: nothing to resume, starting a new study"]
    out = tmp_path / "nosuchdir"
    p = subprocess.run([sys.executable, "-m", "etsmc.cli", "montecarlo", SCENARIO, "--runs", "2",
                        "--out", str(out), "--resume", "--no-progress", "--workers", "1"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert f"{out}: nothing to resume, starting a new study" in p.stderr.splitlines()
    assert (out / "runs.csv").exists()
    p = subprocess.run([sys.executable, "-m", "etsmc.cli", "montecarlo", SCENARIO, "--runs", "2",
                        "--out", str(out), "--resume", "--no-progress", "--workers", "1"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "nothing to resume" not in p.stderr, p.stderr


def test_a_dead_worker_is_one_line_for_every_caller_of_the_process_pool():
    """A worker that dies (here: exits at once) is a MonteCarloError naming it, raised by the
    shared pool itself, so the benchmark's pool says it as the Monte Carlo study's does."""
    from etsmc.montecarlo import MonteCarloError, in_processes

    with pytest.raises(MonteCarloError, match="a worker process died"):
        list(in_processes([(0, os._exit, (1,))], 1, int, ()))


def test_a_manifest_that_is_not_an_object_is_refused_in_one_line(tmp_path):
    from etsmc.montecarlo import MonteCarloError, run_montecarlo

    (tmp_path / "manifest.json").write_text("[]")
    sc = load_scenario("mc_exp1_robustness").replace(**{"simulation.duration": 1.0,
                                                        "metrics.steady_start": 0.5})
    with pytest.raises(MonteCarloError, match="not a JSON object"):
        run_montecarlo(sc, runs=2, seed=0, out=tmp_path, resume=True, progress=False)
