"""etsmc tune: a study's trials survive a kill, run on a Dask cluster, and bad input is refused
in one line before any trial runs."""

from __future__ import annotations

import csv
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import cli

pytest.importorskip("optuna")

from etsmc.tuning import run_tune, show
from etsmc.tuning.scenario import shipped_tuning, strip_tune

# A small study: Experiment 1 on a 6 s horizon, 3 runs per trial, generations of 4 trials.
SMALL = (Path(__file__).parent.parent / "src/etsmc/scenarios/tune_exp1.toml").read_text()
SMALL = (SMALL.replace("duration = 60.0", "duration = 6.0")
         .replace("steady_start = 30.0", "steady_start = 3.0")
         .replace("runs = 50", "runs = 3").replace("population = 20", "population = 4")
         .replace("min_success = 1.0", "min_success = 0.0")
         .replace("max = 1.6e-4", "max = 1.0"))


def _write(tmp_path: Path, text: str = SMALL, name: str = "small.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "etsmc.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def _complete(db: Path) -> list[tuple]:
    """(number, values) of every complete trial, read from the SQLite storage directly."""
    con = sqlite3.connect(db)
    try:
        rows = con.execute(
            "SELECT t.number, v.objective, v.value FROM trials t JOIN trial_values v "
            "ON v.trial_id = t.trial_id WHERE t.state = 'COMPLETE' ORDER BY t.number, "
            "v.objective").fetchall()
    finally:
        con.close()
    out: dict[int, list] = {}
    for number, _, value in rows:
        out.setdefault(number, []).append(value)
    return sorted((n, tuple(v)) for n, v in out.items())


def test_study_writes_front_trials_and_checked_points(tmp_path):
    out = tmp_path / "study"
    res = run_tune(str(_write(tmp_path)), 8, out, progress=False, log=lambda _: None)
    assert res["complete"] == 8
    with open(out / "trials.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 8 and {"mean_energy", "mean_settling_time", "feasible"} <= set(rows[0])
    assert res["front"], "some trial is feasible with these loose limits"
    assert (out / "front.png").stat().st_size > 10_000
    assert "article" in (out / "front.md").read_text()
    # every exported point is a valid scenario whose constrained rows hold
    from etsmc import check, load_scenario

    assert res["files"]
    for path in res["files"]:
        rep = check(load_scenario(str(path)))
        bad = [r.key for r in rep.violated if r.key.startswith(("discrete.", "theorem3.beta"))]
        assert bad == []
    again = show(out)
    assert [r["number"] for r in again["front"]] == [r["number"] for r in res["front"]]
    # the same seed gives the same trials
    res2 = run_tune(str(_write(tmp_path)), 8, tmp_path / "again", progress=False,
                    log=lambda _: None)
    assert [r["mean_energy"] for r in res2["rows"]] == [r["mean_energy"] for r in res["rows"]]


@pytest.mark.slow
def test_killed_study_resumes_without_losing_or_repeating_a_trial(tmp_path):
    scenario, out = _write(tmp_path), tmp_path / "study"
    db = out / "study.db"
    proc = subprocess.Popen([sys.executable, "-m", "etsmc.cli", "tune", str(scenario),
                             "--trials", "400", "--out", str(out), "--no-progress"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            try:
                if db.exists() and len(_complete(db)) >= 6:
                    break
            except sqlite3.OperationalError:  # the storage's tables are being created
                pass
            time.sleep(0.2)
        else:
            pytest.fail("the study finished no trial in time")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    before = _complete(db)
    assert 6 <= len(before) < 400
    target = len(before) + 4
    r = _cli("tune", str(scenario), "--trials", str(target), "--out", str(out), "--resume",
             "--no-progress")
    assert r.returncode == 0, r.stderr
    after = _complete(db)
    assert len(after) == target  # nothing lost, nothing run twice
    assert after[:len(before)] == before or set(before) <= set(after)
    assert "resuming" in r.stdout
    # without --resume the folder is refused
    r = _cli("tune", str(scenario), "--trials", "2", "--out", str(out))
    assert r.returncode == 2 and "--resume" in r.stderr and len(r.stderr.splitlines()) == 1


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        res = run_tune(str(_write(tmp_path)), 4, tmp_path / "dask", progress=False,
                       scheduler=cluster.scheduler_address, log=lambda _: None)
    local = run_tune(str(_write(tmp_path)), 4, tmp_path / "local", progress=False,
                     log=lambda _: None)
    assert res["complete"] == 4
    assert [r["mean_energy"] for r in res["rows"]] == [r["mean_energy"] for r in local["rows"]]


BAD = [
    ('key = "controller.k"\nlow = 0.2', 'key = "controller.kk"\nlow = 0.2', "no such key"),
    ("low = 0.2\nhigh = 5.0\nlog = true", "low = -1.0\nhigh = 5.0\nlog = false",
     "leaves the key's allowed range"),
    ('key = "controller.k"\nlow = 0.2\nhigh = 5.0', 'key = "controller.k"\nlow = 5.0\nhigh = 5.0',
     "empty range"),
    ('metric = "energy"', 'metric = "joules"', "must be one of"),
    ('checks = ["discrete.*", "theorem3.beta"]', 'checks = ["theorem9.*"]', "names no row"),
    ('key = "controller.k"\nlow = 0.2', 'key = "metrics.steady_start"\nlow = 0.2',
     "the metric definitions (by which trials are scored)"),
    ('key = "disturbance.d1.sinusoids.0.amplitude"\ndist = "uniform"\nmode = "scale"',
     'key = "controller.k"\ndist = "uniform"\nmode = "set"',
     "[montecarlo] sets 'controller.k' in every run (mode = 'set'), so tuning it changes nothing"),
]


@pytest.mark.parametrize(("old", "new", "message"), BAD)
def test_bad_tune_sections_exit_2_in_one_line(tmp_path, old, new, message):
    assert old in SMALL
    path = _write(tmp_path, SMALL.replace(old, new, 1))
    r = cli("tune", str(path), "--trials", "2", "--out", str(tmp_path / "out"))
    assert r.returncode == 2, r.stdout + r.stderr
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "out" / "trials.csv").exists()


def test_bad_storage_and_unmeetable_constraint(tmp_path):
    path = _write(tmp_path)
    r = cli("tune", str(path), "--trials", "2", "--out", str(tmp_path / "o"),
            "--storage", "postgresql+nosuchdriver://nobody@nowhere/x")
    assert r.returncode == 2 and "cannot open the study storage" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    impossible = SMALL.replace("max = 1.0", "max = 1e-12")
    r = cli("tune", str(_write(tmp_path, impossible, "imp.toml")), "--trials", "4", "--out",
            str(tmp_path / "imp"), "--no-progress")
    assert r.returncode == 4
    assert "no trial meets every constraint; closest: trial" in r.stderr
    assert "limit.max_position_error" in r.stderr


def test_shipped_tuning_scenarios_load_and_strip():
    from etsmc.tuning.scenario import load_tune_scenario

    names = shipped_tuning()
    assert {"tune_exp1", "tune_exp1_fsmc", "tune_exp2", "tune_exp2_periodic"} <= set(names)
    for name in names:
        ts = load_tune_scenario(name)
        assert ts.spec.param and "[tune]" not in strip_tune(ts.text)


DOC = Path(__file__).parent.parent / "docs" / "tuning.md"


@pytest.mark.slow
@pytest.mark.parametrize("name", shipped_tuning())
def test_shipped_studies_reproduce_the_fronts_in_the_docs(tmp_path, name):
    """Each front printed in ``docs/tuning.md`` is what ``etsmc tune`` computes from the shipped
    scenario and seed, to the last printed digit (whole generations: on any number of workers)."""
    import re

    block = re.search(rf"\$ etsmc tune {name} --out out/{name} --workers 2\n(.*?)```",
                      DOC.read_text(), re.S)
    assert block, f"docs/tuning.md shows no study of {name}"
    want = [line for line in block.group(1).splitlines() if line.startswith("|")]
    r = _cli("tune", name, "--out", str(tmp_path / name), "--workers", "2", "--no-progress",
             timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert [line for line in r.stdout.splitlines() if line.startswith("|")] == want


def test_a_tuned_key_without_a_default_has_no_defaults_point(tmp_path):
    """A key the schema leaves unset (a velocity limit) has no "today's default": the study
    scores the scenario's own values only, instead of failing on the missing default."""
    from etsmc.tuning.scenario import default_values, load_tune_scenario, nominal_values

    text = SMALL.replace("[surface]", '[actuator]\nkind = "limited"\nv_max = 3.0\n\n[surface]', 1)
    text = text.replace('key = "controller.k"\nlow = 0.2', 'key = "actuator.v_max"\nlow = 2.0', 1)
    assert 'key = "actuator.v_max"' in text and "v_max = 3.0" in text
    ts = load_tune_scenario(str(_write(tmp_path, text, "vmax.toml")))
    assert default_values(ts.scenario, ts.spec) is None
    assert nominal_values(ts.scenario, ts.spec)["actuator.v_max"] == 3.0


def _complete_rows(out: Path) -> list[tuple]:
    """Every complete trial of ``out/trials.csv`` but its number (which moves past failed
    trials), sorted."""
    with open(out / "trials.csv") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    keep = [i for i, c in enumerate(head) if c != "number"]
    return sorted(tuple(r[i] for i in keep) for r in rows[1:] if r[head.index("state")] == "COMPLETE")


@pytest.mark.parametrize("stop_at", [5, 11])  # scoring generation 0, then 2 (4 trials each)
def test_stopped_and_resumed_studies_are_the_uninterrupted_study(tmp_path, monkeypatch, stop_at):
    """A study stopped at a trial count inside a generation, or interrupted while a generation is
    being scored, and then resumed, holds the same trials (parameters, objectives, margins) as
    one that never stopped: the sampler's random states are saved with the study, and the
    parents of an interrupted generation are chosen again."""
    import etsmc.tuning.study as study_mod

    path = _write(tmp_path)
    quiet = {"workers": 1, "progress": False, "log": lambda _: None}
    run_tune(str(path), 12, tmp_path / "whole", **quiet)
    run_tune(str(path), 6, tmp_path / "counted", **quiet)  # half-way through generation 2
    run_tune(str(path), 12, tmp_path / "counted", resume=True, **quiet)
    real, calls = study_mod.score, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == stop_at:  # after the two reference points, the trials in order
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(study_mod, "score", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_tune(str(path), 12, tmp_path / "stopped", **quiet)
    monkeypatch.setattr(study_mod, "score", real)
    run_tune(str(path), 12, tmp_path / "stopped", resume=True, **quiet)
    whole = _complete_rows(tmp_path / "whole")
    assert len(whole) == 12
    assert _complete_rows(tmp_path / "counted") == whole
    assert _complete_rows(tmp_path / "stopped") == whole


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_ctrl_c_stops_a_study_in_one_line(tmp_path, workers):
    """Ctrl-C (in the compiled batch with one worker, while waiting for workers with two) stops
    the study with exit 130 and one line, and ``--resume`` finishes it."""
    proc = subprocess.Popen([sys.executable, "-m", "etsmc.cli", "tune", "tune_exp1", "--out",
                             str(tmp_path / "s"), "--workers", workers, "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    db, t0 = tmp_path / "s" / "study.db", time.monotonic()
    while time.monotonic() - t0 < 300:  # one generation told, then Ctrl-C
        time.sleep(0.2)
        try:
            if len(_complete(db)) >= 20:
                break
        except sqlite3.Error:  # not created yet
            pass
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip() == "etsmc: interrupted", err
    r = _cli("tune", "tune_exp1", "--out", str(tmp_path / "s"), "--workers", workers,
             "--no-progress", "--resume", timeout=600)
    assert r.returncode == 0 and "200 complete trials, 99 feasible, 6 on the front" in r.stdout


def test_a_limit_on_an_undefined_metric_is_not_met():
    """A run shorter than the steady window has no steady-state error: a limit on it is violated
    (a large margin), not met by default."""
    import numpy as np

    from etsmc.montecarlo import EXTRA_OUTCOMES, OUTCOMES
    from etsmc.tuning.objectives import metric_margins
    from etsmc.tuning.spec import parse_tune

    spec = parse_tune({"param": [{"key": "controller.k", "low": 0.5, "high": 2.0}],
                       "objective": [{"metric": "energy"}],
                       "limit": [{"metric": "position_error", "stat": "max", "max": 0.01}]},
                      "test")
    out = np.zeros((3, len(OUTCOMES) + len(EXTRA_OUTCOMES)))
    out[:, OUTCOMES.index("position_error")] = np.nan
    assert metric_margins(spec, out, 10.0)["limit.max_position_error"] > 0.0
    out[:, OUTCOMES.index("position_error")] = 0.001
    assert metric_margins(spec, out, 10.0)["limit.max_position_error"] == 0.0


@pytest.mark.parametrize("args", [("tune", "tune_exp1", "--trials", "2", "--out"),
                                  ("tune", "--show")])
def test_without_optuna_tune_says_how_to_install_it(tmp_path, monkeypatch, args):
    """optuna is the ``tune`` extra: without it, one line naming the extra and exit 2 (it was an
    internal error)."""
    monkeypatch.setitem(sys.modules, "optuna", None)  # ``import optuna`` raises ImportError
    r = cli(*args, str(tmp_path / "out"))
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines() == [
        "etsmc: error: etsmc tune needs optuna, which is not installed: pip install 'etsmc[tune]'"]
    assert not (tmp_path / "out").exists()
