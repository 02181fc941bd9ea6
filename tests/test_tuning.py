"""etsmc tune: a study's trials survive a kill, run on a Dask cluster, and bad input is refused
in one line before any trial runs."""

from __future__ import annotations

import contextlib
import csv
import json
import os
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


QUIET = {"workers": 1, "progress": False, "log": lambda _: None}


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
        bad = [r.key for r in rep.violated if r.key == "discrete.boundary_layer"]
        assert bad == []
    again = show(out)
    assert [r["number"] for r in again["front"]] == [r["number"] for r in res["front"]]
    # the same seed gives the same trials
    res2 = run_tune(str(_write(tmp_path)), 8, tmp_path / "again", progress=False,
                    log=lambda _: None)
    assert [r["mean_energy"] for r in res2["rows"]] == [r["mean_energy"] for r in res["rows"]]


@pytest.mark.slow
def test_killed_study_resumes_without_losing_or_repeating_a_trial(tmp_path):
    """A study killed from outside at whatever point it had reached resumes to the uninterrupted
    study's trials."""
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
    assert "resuming" in r.stdout
    assert set(before) <= set(_complete(db))  # nothing lost
    run_tune(str(scenario), target, tmp_path / "whole", **QUIET)
    assert _complete_rows(out) == _complete_rows(tmp_path / "whole")  # nothing run twice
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
    ('checks = ["discrete.boundary_layer"]', 'checks = ["theorem9.*"]', "names no row"),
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


@pytest.mark.parametrize("stop_at", [3, 9])  # scoring generation 0, then 2 (4 trials each)
def test_stopped_and_resumed_studies_are_the_uninterrupted_study(tmp_path, monkeypatch, stop_at):
    """A study stopped at a trial count inside a generation, or interrupted while a generation is
    being scored, and then resumed, holds the same trials (parameters, objectives, margins) as
    one that never stopped: the draws are made again from the stored results."""
    import etsmc.tuning.study as study_mod

    path = _write(tmp_path)
    run_tune(str(path), 12, tmp_path / "whole", **QUIET)
    run_tune(str(path), 6, tmp_path / "counted", **QUIET)  # half-way through generation 2
    run_tune(str(path), 12, tmp_path / "counted", resume=True, **QUIET)
    real, calls = study_mod.score_trial, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == stop_at:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(study_mod, "score_trial", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_tune(str(path), 12, tmp_path / "stopped", **QUIET)
    monkeypatch.setattr(study_mod, "score_trial", real)
    run_tune(str(path), 12, tmp_path / "stopped", resume=True, **QUIET)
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
    # the uninterrupted study's summary, as docs/tuning.md prints it
    import re

    want = re.search(r"\$ etsmc tune tune_exp1 --out out/tune_exp1 --workers 2\n(.*?) in ",
                     DOC.read_text()).group(1)
    assert r.returncode == 0 and want in r.stdout, (want, r.stdout)


def test_a_limit_on_an_undefined_metric_is_not_met():
    """A run shorter than the steady window has no steady-state error: a limit on it is violated
    (a large margin), not met by default."""
    import numpy as np

    from etsmc.montecarlo import OUTCOMES
    from etsmc.tuning.objectives import metric_margins
    from etsmc.tuning.spec import parse_tune

    spec = parse_tune({"param": [{"key": "controller.k", "low": 0.5, "high": 2.0}],
                       "objective": [{"metric": "energy"}],
                       "limit": [{"metric": "position_error", "stat": "max", "max": 0.01}]},
                      "test")
    out = np.zeros((3, len(OUTCOMES)))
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


# --------------------------------------------------------------------------- storage

def _open(tmp_path: Path, text: str = SMALL):
    """A tuning scenario and its study in a new SQLite storage."""
    from etsmc.tuning.scenario import fingerprint, load_tune_scenario
    from etsmc.tuning.storage import open_study

    ts = load_tune_scenario(str(_write(tmp_path, text)))
    url = f"sqlite:///{tmp_path / 'unit.db'}"
    return ts, open_study(ts.scenario.name, ts.source, fingerprint(ts), ts.spec, url, url)


def _first_draws(ts, study, n: int = 4):
    from etsmc.tuning.planner import Planner

    planner = Planner(ts, study.directions)
    planner.advance(n, lambda d: None)
    return planner.wanted(n)


def test_two_claims_of_one_slot_the_first_wins(tmp_path):
    """Two processes claiming one draw at once (each read the study before the other's claim):
    the first claim is the slot's, the second withdraws without running anything, and the
    study's tables show one trial."""
    from etsmc.tuning.storage import Owner

    ts, study = _open(tmp_path)
    d = _first_draws(ts, study)[0]
    view_a, view_b = study.view(), study.view()
    a = study.claim(d, Owner("host-a", 1, "a"), view_a)
    b = study.claim(d, Owner("host-b", 2, "b"), view_b)
    assert a is not None and b is None
    fresh = study.view()
    assert fresh.winner(d.slot).number == a.number
    lost = [t for t in fresh.of_slot(d.slot) if t.number != a.number]
    assert [(t.state.name, t.user_attrs["lost"]) for t in lost] == [("FAIL", a.number)]
    assert [t.number for t in fresh.reported()] == [a.number]


def test_a_trial_left_running_by_a_killed_process_is_claimed_again(tmp_path):
    """A trial whose owner died (on this machine: its process is gone; elsewhere: its lease
    expired) is failed by the next process, and its draw is free again; a live owner's is
    not."""
    import socket

    from etsmc.tuning.storage import GRACE, Owner, stale

    ts, study = _open(tmp_path)
    d0, d1, d2 = _first_draws(ts, study)[:3]
    gone = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)
    here = socket.gethostname()
    study.claim(d0, Owner(here, gone, "dead"), study.view())
    study.claim(d1, Owner(here, os.getpid(), "alive"), study.view())
    remote = study.claim(d2, Owner("elsewhere", 1, "remote"), study.view())
    view = study.view()
    assert not any(view.free(d.slot) for d in (d0, d1, d2))
    me = Owner.here()
    assert study.recover(view, me) == 1
    assert view.free(d0.slot) and not view.free(d1.slot) and not view.free(d2.slot)
    # another machine's owner: alive while its lease is renewed, stale once it expires
    at = remote.user_attrs["owner"]["at"]
    assert not stale(remote, {}, at + GRACE - 1, here)
    assert stale(remote, {}, at + GRACE + 1, here)
    assert not stale(remote, {"remote": at + GRACE}, at + GRACE + 1, here)


def test_a_repeated_parameter_set_is_not_scored_again(tmp_path, monkeypatch):
    """NSGA-II draws a parent's parameters again now and then: that trial takes the complete
    trial's results (scoring is a function of the parameters) instead of running again."""
    import etsmc.tuning.study as study_mod

    real, calls = study_mod.score_trial, []

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(study_mod, "score_trial", counted)
    res = run_tune(str(_write(tmp_path)), 12, tmp_path / "s", **QUIET)
    params = [tuple(r[p] for p in ("controller.beta1", "controller.k", "controller.k_s",
                                   "surface.lam", "controller.switching_width"))
              for r in res["rows"]]
    assert res["complete"] == 12 and len(set(params)) < 12  # this seed repeats a set
    assert len(calls) == len(set(params))
    for i, p in enumerate(params):
        first = res["rows"][params.index(p)]
        assert {k: v for k, v in res["rows"][i].items() if k != "number"} == \
            {k: v for k, v in first.items() if k != "number"}


def test_resume_or_storage_of_another_study_is_refused_in_one_line(tmp_path):
    """A folder or a storage holding the study of another scenario or [tune] section under the
    same name is refused before anything runs, and nothing is written into it; a change of
    comments only is the same study."""
    import optuna

    path = _write(tmp_path)
    run_tune(str(path), 4, tmp_path / "a", **QUIET)
    db = tmp_path / "a" / "study.db"
    before = _complete(db)
    other = _write(tmp_path, SMALL.replace("seed = 0", "seed = 1"), "other.toml")
    for args in (("--out", str(tmp_path / "a"), "--resume"),
                 ("--out", str(tmp_path / "b"), "--storage", f"sqlite:///{db}"),
                 ("--out", str(tmp_path / "c"), "--storage", f"sqlite:///{db}", "--resume")):
        r = cli("tune", str(other), "--trials", "8", "--no-progress", *args)
        assert r.returncode == 2, r.stdout + r.stderr
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert "another scenario or [tune] section" in r.stderr, r.stderr
    assert _complete(db) == before
    commented = _write(tmp_path, "# the same study, commented\n" + SMALL, "commented.toml")
    r = cli("tune", str(commented), "--trials", "8", "--no-progress", "--out",
            str(tmp_path / "a"), "--resume")
    assert r.returncode == 0, r.stderr
    assert len(_complete(db)) == 8
    # a study of an etsmc from before fingerprints: refused, not continued
    legacy = tmp_path / "legacy.db"
    optuna.create_study(storage=f"sqlite:///{legacy}", study_name="etsmc-tune-tune_exp1",
                        directions=["minimize", "minimize"])
    r = cli("tune", str(path), "--trials", "4", "--out", str(tmp_path / "d"), "--storage",
            f"sqlite:///{legacy}", "--resume")
    assert r.returncode == 2 and "an earlier etsmc" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


KILLS = [("drawn:2", "1"), ("claimed:1", "1"), ("claimed:6", "2"), ("scored:5", "1"),
         ("telling:3", "2"), ("told:7", "1")]


@pytest.fixture(scope="module")
def whole_study(tmp_path_factory) -> list[tuple]:
    """The complete trials of SMALL's uninterrupted 12-trial study."""
    tmp = tmp_path_factory.mktemp("whole")
    run_tune(str(_write(tmp)), 12, tmp / "study", **QUIET)
    return _complete_rows(tmp / "study")


def _states(db: Path) -> dict[str, int]:
    con = sqlite3.connect(db)
    try:
        return dict(con.execute("SELECT state, count(*) FROM trials GROUP BY state").fetchall())
    finally:
        con.close()


@pytest.mark.slow
@pytest.mark.parametrize(("point", "workers"), KILLS)
def test_a_kill_at_any_point_resumes_to_the_uninterrupted_study(tmp_path, whole_study, point,
                                                                workers):
    """``kill -9`` (the ``ETSMC_TUNE_KILL_AT`` hook) after a batch is drawn, between a claim and
    anything else, after a score arrives, half-way through telling it, after a trial is
    complete, with one worker or two: ``--resume`` fails the trials the kill left running and
    ends with the uninterrupted study's trials."""
    from etsmc.tuning.study import KILL_AT

    scenario, out = _write(tmp_path), tmp_path / "study"
    args = ["tune", str(scenario), "--trials", "12", "--out", str(out), "--workers", workers,
            "--no-progress"]
    r = subprocess.run([sys.executable, "-m", "etsmc.cli", *args], capture_output=True,
                       text=True, timeout=300, env={**os.environ, KILL_AT: point})
    assert r.returncode == -signal.SIGKILL, r.stderr
    left = _states(out / "study.db").get("RUNNING", 0)
    assert left >= (point.split(":")[0] in ("claimed", "scored", "telling"))
    r = _cli("tune", *args[1:], "--resume", timeout=300)
    assert r.returncode == 0, r.stderr
    assert _states(out / "study.db").get("RUNNING", 0) == 0
    assert _complete_rows(out) == whole_study


def _scored(url: str) -> list[tuple]:
    """(slot, owner's pid) of every complete trial that was scored (not a copy)."""
    from etsmc.tuning.storage import COPY_OF, View, open_storage, slot_of

    storage = open_storage(url)
    (study,) = storage.get_all_studies()
    view = View(storage, storage.get_study_id_from_name(study.study_name))
    return [(slot_of(t), t.user_attrs["owner"]["pid"]) for t in view.trials.values()
            if t.state.name == "COMPLETE" and COPY_OF not in t.user_attrs]


@pytest.mark.slow
def test_processes_joining_one_storage_run_each_trial_once(tmp_path):
    """A second process joining a running study (``--resume`` on its storage) takes its share
    of the trials; no parameter set is scored twice, and both end with the study one process
    would have run alone."""
    scenario, url = _write(tmp_path), f"sqlite:///{tmp_path / 'shared.db'}"

    def command(out: str, *extra: str) -> list[str]:
        # 120 trials: long enough that the second process, started once the first has finished
        # a trial, joins before the end even when its start takes half a minute on a busy machine
        return [sys.executable, "-m", "etsmc.cli", "tune", str(scenario), "--trials", "120",
                "--out", str(tmp_path / out), "--storage", url, "--no-progress", *extra]

    first = subprocess.Popen(command("a"), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        with contextlib.suppress(sqlite3.Error):  # the tables are being created
            if _complete(tmp_path / "shared.db"):  # the first is under way
                break
        time.sleep(0.1)
    second = _cli(*command("b", "--resume")[3:], timeout=300)
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0 and second.returncode == 0, err + second.stderr
    run_tune(str(scenario), 120, tmp_path / "alone", **QUIET)
    alone = _complete_rows(tmp_path / "alone")
    assert _complete_rows(tmp_path / "a") == _complete_rows(tmp_path / "b") == alone
    scored = _scored(url)
    slots = [slot for slot, _ in scored]
    assert len(slots) == len(set(slots))  # no parameter set scored twice
    assert len({pid for _, pid in scored}) == 2  # both processes scored trials


@pytest.mark.slow
def test_a_shared_start_opens_one_new_storage_from_several_processes(tmp_path):
    """Three processes started at once on one new storage (the documented shared start, each
    with --resume) create its tables and the study once between them and run it together."""
    scenario, url = _write(tmp_path), f"sqlite:///{tmp_path / 'new.db'}"
    procs = [subprocess.Popen([sys.executable, "-m", "etsmc.cli", "tune", str(scenario),
                               "--trials", "12", "--out", str(tmp_path / f"p{i}"), "--storage",
                               url, "--resume", "--no-progress"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for i in range(3)]
    errors = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], errors
    run_tune(str(scenario), 12, tmp_path / "alone", **QUIET)
    for i in range(3):
        assert _complete_rows(tmp_path / f"p{i}") == _complete_rows(tmp_path / "alone")
    slots = [slot for slot, _ in _scored(url)]
    assert len(slots) == len(set(slots))


EXP2 = (Path(__file__).parent.parent / "src/etsmc/scenarios/tune_exp2.toml").read_text()
EXP2 = EXP2.replace("duration = 60.0", "duration = 6.0").replace("steady_start = 30.0",
                                                                  "steady_start = 3.0")
FRONT_62 = {"controller.beta2": 30.0, "controller.beta3": 90.0, "controller.k": 1.654,
            "controller.k_s": 1.373, "controller.switching_width": 0.2268,
            "trigger.delta": 0.008882}
"""Trial 62 of the front docs/tuning.md printed for tune_exp2 when (3.45) was checked on the
nominal scenario only, with beta_2 and beta_3 raised until (3.45) holds there under Theorem 1's
Gamma in the proof's form (3.20) (beta_3 of about 88 at least; 7 of the 16 draws still fail)."""


def test_check_rows_must_hold_on_every_draw_of_the_robustness_set(tmp_path):
    """(3.45) holds for trial 62's gains in the nominal scenario but not in the region of some
    draws (their initial poses lie farther out): the trial misses the constraint, by the worst
    draw, and its summary counts the draws that fail, each found again here from the draw's own
    scenario made independently (Monte Carlo's sampling, validated in full)."""
    from etsmc import check
    from etsmc.config import Scenario
    from etsmc.montecarlo import sample
    from etsmc.tuning.evaluate import score_trial
    from etsmc.tuning.objectives import check_margins
    from etsmc.tuning.scenario import base_data, load_tune_scenario, trial_scenario

    ts = load_tune_scenario(str(_write(tmp_path, EXP2, "exp2.toml")))
    sc = trial_scenario(base_data(ts.scenario), ts.spec, FRONT_62)
    nominal = check_margins(ts.spec, check(sc))
    assert nominal and all(m == 0.0 for m in nominal.values())
    data = json.loads(sc.model_dump_json())
    draws = [check(Scenario.model_validate(sample(sc, data, run, ts.spec.seed)[0]))
             for run in range(ts.spec.runs)]
    failing = {k: sum(check_margins(ts.spec, r)[k] > 0.0 for r in draws) for k in nominal}
    worst = {k: max(check_margins(ts.spec, r)[k] for r in draws) for k in nominal}
    assert sum(failing.values()) > 0
    res = score_trial(sc.model_dump_json(), ts.spec)
    for key in nominal:
        assert res["margins"][key] == worst[key]
        assert res["summary"][f"fails:{key}"] == failing[key]


INVARIANT = [
    # the actuator applies every command: no time saturated in any trial
    ([('[[tune.objective]]\nmetric = "energy"', '[[tune.objective]]\nmetric = "time_saturated"')],
     2, "tune.objective.0: time_saturated is 0 in every trial"),
    ([("[[tune.limit]]", '[[tune.limit]]\nmetric = "time_saturated"\nmin = 0.5\n[[tune.limit]]')],
     2, "tune.limit.0: min = 0.5 is never met: time_saturated is 0 in every trial"),
    # every-step sampling: the same transmissions in every trial (before: ranked nothing, silently)
    ([('[[tune.objective]]\nmetric = "energy"', '[[tune.objective]]\nmetric = "transmissions"')],
     2, "tune.objective.0: transmissions is the same in every trial"),
    ([("[[tune.limit]]", '[[tune.limit]]\nmetric = "time_saturated"\nmax = 0.5\n[[tune.limit]]')],
     0, "warning: small.toml: tune.limit.0 constrains nothing: time_saturated is 0"),
    # with the surface's lambda not tuned (lambda_s instead), nothing tuned enters Theorem 1's
    # kappa_1 > 76 (the region would, through lambda), which fails whatever the gains
    ([('key = "surface.lam"\nlow = 0.3\nhigh = 3.0', 'key = "controller.lambda_s"\nlow = 0.01\nhigh = 0.1'),
      ('checks = ["discrete.boundary_layer"]',
       'checks = ["discrete.boundary_layer", "theorem1.kappa1"]')],
     2, "selects 'theorem1.kappa1', which no tuned key changes and which fails"),
    # nor does Assumption 1 (the reference's) depend on the gains
    ([('checks = ["discrete.boundary_layer"]',
       'checks = ["discrete.boundary_layer", "assumption1.*"]')],
     0, "tune.checks.1 = 'assumption1.*' constrains nothing: assumption1.g hold(s) whatever"),
]


@pytest.mark.parametrize(("changes", "code", "message"), INVARIANT)
def test_constraints_and_objectives_no_tuned_key_changes(tmp_path, monkeypatch, changes, code,
                                                        message):
    """An objective or a constraint that is the same in every trial is refused (exit 2, before
    any trial) when no trial could meet it or it ranks nothing, and warned about (one line on
    stderr) when it holds in every trial."""
    text = SMALL
    for old, new in changes:
        assert old in text
        text = text.replace(old, new, 1)
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, text)
    r = cli("tune", "small.toml", "--trials", "4", "--out", "out", "--no-progress")
    assert r.returncode == code, r.stdout + r.stderr
    lines = [line for line in r.stderr.splitlines() if message in line]
    assert len(lines) == 1, r.stderr
    assert (tmp_path / "out" / "trials.csv").exists() == (code == 0)


def test_tune_respects_the_folder_lock_and_other_commands_folders(tmp_path, monkeypatch):
    """A new study holds its folder's lock; --resume joins only another etsmc tune's folder;
    a folder of etsmc run or etsmc montecarlo is refused, and etsmc run refuses a study's
    folder (each in one line, before anything is written). Before: etsmc tune wrote its study
    into a folder a running Monte Carlo study held, and into a Monte Carlo study's folder."""
    from etsmc.lock import LOCK_FILE

    monkeypatch.chdir(tmp_path)
    _write(tmp_path)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        held = tmp_path / "held"
        held.mkdir()
        (held / LOCK_FILE).write_text(json.dumps({
            "pid": sleeper.pid, "host": __import__("socket").gethostname(),
            "command": "etsmc montecarlo mine.toml --out held"}) + "\n")
        for extra in ((), ("--resume",)):
            r = cli("tune", "small.toml", "--trials", "2", "--out", "held", "--no-progress",
                    *extra)
            assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
            assert "locked by another etsmc command" in r.stderr and "montecarlo" in r.stderr
        assert sorted(p.name for p in held.iterdir()) == [LOCK_FILE]
        # a live etsmc tune holding the folder: --resume joins it (not refused by the lock)
        (held / LOCK_FILE).write_text(json.dumps({
            "pid": sleeper.pid, "host": __import__("socket").gethostname(),
            "command": "etsmc tune small.toml --out held"}) + "\n")
        r = cli("tune", "small.toml", "--trials", "2", "--out", "held", "--no-progress",
                "--resume")
        assert "locked" not in r.stderr, r.stderr
    finally:
        sleeper.kill()
    mc = tmp_path / "mc"
    mc.mkdir()
    (mc / "runs.csv").write_text("run\n")
    r = cli("tune", "small.toml", "--trials", "2", "--out", "mc", "--no-progress")
    assert r.returncode == 2 and "holds the results of etsmc montecarlo (runs.csv)" in r.stderr
    r = cli("run", "small.toml", "--out", "held", "--no-figures")
    assert r.returncode == 2 and "holds the results of etsmc tune" in r.stderr, r.stderr
    (tmp_path / "mid").mkdir()  # a Monte Carlo study interrupted before its runs.csv
    (tmp_path / "mid" / "manifest.json").write_text("{}")
    r = cli("bench", "--out", "mid", "--no-progress")
    assert r.returncode == 2 and "holds the results of etsmc montecarlo (manifest.json)" in \
        r.stderr, r.stderr


def test_an_older_metric_name_warns_where_users_see_it():
    """``events`` (now ``transmissions``) in a [tune] section: a FutureWarning, which Python and
    the CLI show by default (a DeprecationWarning was hidden from the command's user)."""
    from etsmc.tuning.spec import parse_tune

    with pytest.warns(FutureWarning, match="'events' is the older name of 'transmissions'"):
        spec = parse_tune({"param": [{"key": "trigger.delta", "low": 0.01, "high": 0.1}],
                           "objective": [{"metric": "events"}]}, "test")
    assert spec.objective[0].metric == "transmissions"


def test_resume_with_fewer_trials_than_the_study_holds_says_the_true_count(tmp_path):
    """A study of 6 finished trials resumed with --trials 2: the line says 6 and that nothing
    runs (it said "2 trial(s) already finished, 0 to go"), and the outcome counts the 6."""
    path, out = _write(tmp_path), tmp_path / "study"
    run_tune(str(path), 6, out, **QUIET)
    said = []
    res = run_tune(str(path), 2, out, resume=True, **{**QUIET, "log": said.append})
    assert said == ["resuming: the study holds 6 finished trial(s), more than the 2 asked "
                    "(--trials): nothing to run"]
    assert res["complete"] == 6 == len(_complete(out / "study.db"))


def test_resume_of_a_missing_folder_says_it_starts_a_new_study(tmp_path):
    out = tmp_path / "nosuchdir"
    r = _cli("tune", str(_write(tmp_path)), "--trials", "1", "--out", str(out), "--resume",
             "--no-progress")
    assert r.returncode == 0, r.stderr
    assert f"{out}: nothing to resume, starting a new study" in r.stderr.splitlines()
    notes = []
    run_tune(str(_write(tmp_path)), 1, out, resume=True, note=notes.append, **QUIET)
    assert notes == []  # a study to resume now
