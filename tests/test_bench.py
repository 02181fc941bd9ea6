"""etsmc bench: the suite, the runner, the leaderboard and the command (docs/bench.md)."""

from __future__ import annotations

import json
import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import cli

import etsmc
from etsmc.bench import load_suite, runner
from etsmc.bench import suite as suite_mod
from etsmc.metrics import METRICS, metrics_json, run_metrics

TINY = textwrap.dedent("""
    [suite]
    name = "etsmc-bench"
    version = "v1"
    seed = 7

    [base]
    simulation = { dt = 0.01, integrator = "rk4", max_error = 5.0 }
    surface = { xi = 0.5, lam = 1.0, alpha3 = 1.0 }
    metrics = { settle_fraction = 0.01 }

    [poses]
    radius = 1.0
    heading = [-0.5, 0.5]

    [tiers.quick]
    duration = 4.0
    steady_start = 2.0
    poses = 2
    references = ["circle", "polyline"]
    conditions = ["nominal", "sensor"]

    [references.circle]
    tolerance = 0.5
    reference = { initial_pose = [0.0, 0.0, 0.0], v = { constant = 0.7 }, omega = { constant = 0.6 } }

    [references.polyline]
    tolerance = 0.5
    [references.polyline.reference]
    kind = "polyline"
    points = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]
    speed = 0.5
    radius = 0.5
    transition = 0.3
    closed = true

    [conditions.nominal]

    [conditions.sensor]
    sensor = { kind = "noisy", noise_std = [0.005, 0.005, 0.002], period = 0.02 }

    [entries.proposed]
    label = "proposed"
    controller = { kind = "proposed" }
    observer = { kind = "adaptive" }
    trigger = { kind = "every_step" }

    [entries.proposed_et]
    label = "proposed ET"
    controller = { kind = "proposed_et" }
    observer = { kind = "adaptive" }
    trigger = { kind = "article", delta = 0.02, omega_m = 0.6 }

    [entries.kanayama]
    label = "Kanayama"
    controller = { kind = "kanayama" }
    observer = { kind = "none" }

    [entries.missing]
    label = "a trigger kind nobody registered"
    controller = { kind = "proposed_et" }
    trigger = { kind = "no_such_rule" }

    [custom]
    observer = { kind = "none" }
    trigger = { kind = "every_step" }
    """)

RUNAWAY = textwrap.dedent('''
    """A controller that drives straight at 5 m/s whatever the error: it leaves any reference."""
    from typing import ClassVar, Literal

    import numpy as np
    from pydantic.dataclasses import dataclass

    from etsmc.components.contract import layout
    from etsmc.params import STRICT
    from etsmc.reference import REF

    L = layout("Runaway", "speed")


    def runaway_compute(p, x, t, dt, E, ref, d_hat):
        return (p[L.speed], 0.0), (E[0], E[2]), x


    def runaway_surface(p, x, E, ref):
        return E[0], E[2]


    @dataclass(frozen=True, config=STRICT)
    class Runaway:
        kind: Literal["bench_runaway"] = "bench_runaway"
        speed: float = 5.0
        name: ClassVar[str] = "bench_runaway"
        role: ClassVar[str] = "controller"
        layout: ClassVar = L
        compiled: ClassVar[bool] = False

        def pack(self, ctx):
            return np.array([self.speed], dtype=np.float64)

        def initial_state(self, ctx):
            return np.zeros(0)

        compute = staticmethod(runaway_compute)
        surface = staticmethod(runaway_surface)


    def fragile_compute(p, x, t, dt, E, ref, d_hat):
        if t > 1.0 and ref[REF.omega_r] == 0.0:  # on a straight piece, after a second
            raise ZeroDivisionError("fragile: no turn to follow")
        return (ref[REF.v_r], ref[REF.omega_r]), (E[0], E[2]), x


    @dataclass(frozen=True, config=STRICT)
    class Fragile(Runaway):
        kind: Literal["bench_fragile"] = "bench_fragile"
        name: ClassVar[str] = "bench_fragile"
        compute = staticmethod(fragile_compute)


    @dataclass(frozen=True, config=STRICT)
    class Short(Runaway):
        def pack(self, ctx):
            return np.zeros(0)
    ''')


@pytest.fixture
def tiny(tmp_path, monkeypatch):
    """The tiny suite as the shipped v1, and a module of test controllers on the path; the
    kinds a test registers (``module:Class`` entries) are unregistered after it, so that the
    registry other tests read is the shipped one."""
    from etsmc import components

    components.kinds("controller")
    saved = {role: dict(k) for role, k in components._KINDS.items()}
    origin = dict(components._ORIGIN)
    yield from _tiny(tmp_path, monkeypatch)
    changed = any(components._KINDS[role] != saved[role] for role in saved)
    for role, k in saved.items():
        components._KINDS[role].clear()
        components._KINDS[role].update(k)
    components._ORIGIN.clear()
    components._ORIGIN.update(origin)
    if changed:  # the views of the registry (schema, dispatch) follow it back
        for hook in components._HOOKS:
            hook()


def _tiny(tmp_path, monkeypatch):
    root = tmp_path / "suites"
    (root / "v1").mkdir(parents=True)
    (root / "v1" / "suite.toml").write_text(TINY)
    monkeypatch.setattr(suite_mod, "VERSIONS_ROOT", root)
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "bench_runaway_mod.py").write_text(RUNAWAY)
    monkeypatch.syspath_prepend(str(mods))
    yield tmp_path


def _one_line_error(proc) -> str:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("etsmc: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def _table(text: str) -> str:
    """The leaderboard table (the first Markdown table) of a text."""
    return "\n".join(ln for ln in text.split("\n\n## ")[0].splitlines() if ln.startswith("|"))


# --------------------------------------------------------------------------- the shipped suite

def test_the_shipped_suite_has_its_tiers_and_entries():
    s = load_suite("v1")
    assert s.tag == "etsmc-bench v1"
    quick, full = s.tasks("quick"), s.tasks("full")
    assert len(quick) >= 20 and len(full) > len(quick)
    assert s.tiers["full"].poses > s.tiers["quick"].poses
    assert s.tiers["full"].duration > s.tiers["quick"].duration
    assert {"proposed", "proposed_et", "proposed_et_periodic", "fsmc_do1", "fc_do2", "nath",
            "kanayama", "proposed_et_relative", "proposed_et_dynamic"} <= set(s.entries)
    # every quick task is a valid scenario for an entry of each controller kind
    for task in quick:
        _, sc = task.scenario("nath", s.entries["nath"])
        assert sc.montecarlo.max_position_error == task.tolerance


def test_a_missing_version_is_refused():
    with pytest.raises(suite_mod.BenchError, match="suite version 'v9' does not exist"):
        load_suite("v9")


# --------------------------------------------------------------------------- end to end

def test_tiny_suite_end_to_end(tiny):
    out = tiny / "out"
    proc = cli("bench", "--out", out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    # the entry of a kind nobody registered is skipped, in one warning line
    assert proc.stderr.count("entry 'missing' skipped") == 1
    for name in ("leaderboard.md", "leaderboard.csv", "index.html", "ranks.png",
                 "transmissions.png", "bench.json"):
        assert (out / name).is_file(), name
    md = (out / "leaderboard.md").read_text()
    assert md.startswith("# Leaderboard: etsmc-bench v1, tier quick")
    # the command prints the leaderboard that leaderboard.md holds
    assert _table(proc.stdout) == _table(md)
    assert "Leaderboard" in (out / "index.html").read_text()
    rows = (out / "leaderboard.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * (1 + 4)  # header, 3 entries over all tasks and per task
    assert all(r.startswith("etsmc-bench v1,quick,") for r in rows[1:])
    # every result names the suite and its version; every entry ran on the same draws
    poses = {}
    for path in (out / "results").rglob("*.json"):
        rec = json.loads(path.read_text())
        assert (rec["suite"], rec["version"]) == ("etsmc-bench", "v1")
        cols = rec["columns"]
        draws = [r[cols.index("robot.initial_pose.x"):cols.index("simulation.seed") + 1]
                 for r in rec["rows"]]
        poses.setdefault(rec["task"], []).append(draws)
    assert len(poses) == 4
    for task, draws in poses.items():
        assert all(d == draws[0] for d in draws), task
    assert len({json.dumps(d[0]) for d in poses.values()}) > 1  # tasks draw their own poses


def test_the_leaderboard_ranks_as_documented():
    from etsmc.bench.leaderboard import ranks

    row = lambda s, e: {"success": s, "rms_position_error": e}
    got = ranks({"a": row(2, 0.5), "b": row(3, 0.9), "c": row(2, 0.1), "d": row(2, 0.5),
                 "e": row(0, math.nan)})
    assert got == {"b": 1.0, "c": 2.0, "a": 3.5, "d": 3.5, "e": 5.0}


def interrupt_after(n: int, monkeypatch):
    """Make the benchmark's scoring raise KeyboardInterrupt (a Ctrl-C) after ``n`` pairs, in
    this process; return the real scoring function (to put back)."""
    real, calls = runner.score, []

    def killed(*args, **kwargs):
        calls.append(1)
        if len(calls) > n:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "score", killed)
    return real


def test_resume_after_an_interruption_gives_the_identical_leaderboard(tiny, monkeypatch):
    whole = tiny / "whole"
    assert cli("bench", "--out", whole, "--no-progress").returncode == 0
    part = tiny / "part"
    real = interrupt_after(5, monkeypatch)
    proc = cli("bench", "--out", part, "--no-progress")
    assert proc.returncode == 130
    assert "interrupted after 5 of 12 (entry, task) results" in proc.stderr
    assert "rerun with --resume" in proc.stderr
    assert len(list((part / "results").rglob("*.json"))) == 5
    assert not (part / "leaderboard.md").exists()
    monkeypatch.setattr(runner, "score", real)
    # without --resume the folder is refused; with it, only what is missing runs
    _one_line_error(cli("bench", "--out", part, "--no-progress"))
    proc = cli("bench", "--out", part, "--no-progress", "--resume")
    assert proc.returncode == 0, proc.stderr
    assert "resuming: 5 of 12" in proc.stdout
    for name in ("leaderboard.md", "leaderboard.csv"):
        assert (part / name).read_text() == (whole / name).read_text()


def test_worker_processes_give_the_same_leaderboard(tiny):
    one, two = tiny / "one", tiny / "two"
    args = ("--no-progress", "--controller", "kanayama", "--controller", "proposed_et",
            "--controller", "bench_runaway_mod:Runaway")
    assert cli("bench", "--out", one, *args).returncode == 0
    proc = cli("bench", "--out", two, "--workers", "2", *args)
    assert proc.returncode == 0, proc.stderr
    for name in ("leaderboard.md", "leaderboard.csv"):
        assert (two / name).read_text() == (one / name).read_text()


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("args, says", [
    (["--controller", "no_such_controller"], "'no_such_controller': not an entry"),
    (["--controller", "no_such_module_xyz:Thing"], "does not import: ModuleNotFoundError"),
    (["--controller", "bench_runaway_mod:Nothing"], "does not import: AttributeError"),
    (["--controller", "bench_runaway_mod:L"], "neither a controller class nor a callable policy"),
    (["--controller", "bench_runaway_mod:Short"], "pack(ctx) has 0 values"),
    (["--suite-version", "v0"], "suite version 'v0' does not exist"),
    (["--suite", "huge"], "'huge': not a tier"),
])
def test_bad_input_is_one_line_exit_2(tiny, args, says):
    line = _one_line_error(cli("bench", "--out", tiny / "out", "--no-progress", *args))
    assert says in line, line


def test_resume_refuses_a_folder_of_another_version(tiny):
    out = tiny / "out"
    out.mkdir()
    (out / "bench.json").write_text(json.dumps({"suite": "etsmc-bench", "version": "v0"}))
    line = _one_line_error(cli("bench", "--out", out, "--no-progress", "--resume"))
    assert "holds results of suite etsmc-bench v0, not etsmc-bench v1" in line


# --------------------------------------------------------------------------- entries

def test_a_diverging_entry_is_scored_diverged_and_the_benchmark_goes_on(tiny):
    out = tiny / "out"
    proc = cli("bench", "--out", out, "--no-progress", "--controller", "kanayama",
               "--controller", "bench_runaway_mod:Runaway")
    assert proc.returncode == 0, proc.stderr
    rows = {r.split(",")[3]: r.split(",") for r in
            (out / "leaderboard.csv").read_text().splitlines()[1:] if r.split(",")[2] == "all"}
    head = (out / "leaderboard.csv").read_text().splitlines()[0].split(",")
    runaway, kanayama = rows["bench_runaway"], rows["kanayama"]
    assert runaway[head.index("diverged")] == runaway[head.index("runs")] == "8"
    assert runaway[head.index("success")] == "0"
    assert kanayama[head.index("diverged")] == "0"
    # the diverged runs are the engine's (beyond max_error), not a failure of the entry
    rec = json.loads((out / "results" / "bench_runaway" / "circle-nominal.json").read_text())
    assert rec["error"] is None
    assert {r[rec["columns"].index("status")] for r in rec["rows"]} == {2}
    assert float(runaway[head.index("rank")]) > float(kanayama[head.index("rank")])  # below


def test_an_entry_that_fails_on_a_task_is_diverged_there_and_listed(tiny):
    out = tiny / "out"
    proc = cli("bench", "--out", out, "--no-progress", "--controller", "bench_runaway_mod:Fragile")
    assert proc.returncode == 0, proc.stderr
    failed = json.loads((out / "results" / "bench_fragile" / "polyline-nominal.json").read_text())
    assert failed["error"] == "ZeroDivisionError: fragile: no turn to follow"
    assert failed["rows"] == []
    fine = json.loads((out / "results" / "bench_fragile" / "circle-nominal.json").read_text())
    assert fine["error"] is None and len(fine["rows"]) == 2
    md = (out / "leaderboard.md").read_text()
    assert "- `bench_fragile` on `polyline-nominal`: ZeroDivisionError" in md
    row = next(r.split(",") for r in (out / "leaderboard.csv").read_text().splitlines()
               if r.split(",")[2:4] == ["polyline-nominal", "bench_fragile"])
    head = (out / "leaderboard.csv").read_text().splitlines()[0].split(",")
    assert row[head.index("diverged")] == row[head.index("runs")] == "2"


# --------------------------------------------------------------------------- one definition

def test_an_exported_task_run_by_etsmc_run_gives_the_bench_row(tiny):
    out, tasks = tiny / "out", tiny / "tasks"
    assert cli("bench", "--out", out, "--no-progress", "--controller", "proposed_et").returncode == 0
    proc = cli("bench", "--export", tasks, "--controller", "proposed_et")
    assert proc.returncode == 0, proc.stderr
    assert len(list(tasks.rglob("*.toml"))) == 4
    for task in ("circle-sensor", "polyline-nominal"):
        run_out = tiny / f"run-{task}"
        proc = cli("run", tasks / "proposed_et" / f"{task}.toml", "--out", run_out,
                   "--no-figures")
        assert proc.returncode in (0, 3), proc.stderr
        nested = json.loads((run_out / "metrics.json").read_text())
        rec = json.loads((out / "results" / "proposed_et" / f"{task}.json").read_text())
        row = dict(zip(rec["columns"], rec["rows"][0], strict=True))
        for m in METRICS:
            node = nested
            for k in m.json:
                node = node[k]
            want, got = row[m.key], node
            if want is None or got is None:
                assert want is None and got is None, m.key
            elif m.key.startswith("settling_time"):
                assert abs(got - want) <= 0.01 + 1e-12, m.key
            else:
                assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12), m.key


def test_rms_position_error_is_the_root_mean_square_over_the_window():
    sc = etsmc.load_scenario("exp1_case1").with_sections(
        simulation='{"dt": 0.01, "duration": 12.0}', metrics='{"steady_start": 5.0}')
    res = etsmc.simulate(sc)
    got = run_metrics(res, sc.metrics)["rms_position_error"]
    window = res.t >= 5.0 - 1e-12
    e = np.asarray(res.E)
    want = math.sqrt(np.mean(e[window, 0] ** 2 + e[window, 1] ** 2))
    assert math.isclose(got, want, rel_tol=1e-12)
    assert got < run_metrics(res, sc.metrics)["position_error"]  # the RMS is below the max
    assert metrics_json(res, sc.metrics)["rms_position_error"] == pytest.approx(want, rel=1e-12)


# --------------------------------------------------------------------------- the shipped tier

DOC = Path(__file__).resolve().parents[1] / "docs" / "bench.md"


@pytest.mark.slow
@pytest.mark.parametrize("tier", ["quick", "full"])
def test_each_tier_runs_and_its_leaderboard_is_the_one_in_the_docs(tmp_path, tier):
    proc = cli("bench", "--suite", tier, "--out", tmp_path / tier, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    table = _table(proc.stdout)
    assert table.count("\n") >= 2 + 6  # every shipped baseline entry is a row
    shown = re.search(rf"<!-- {tier} leaderboard -->\n(.*?)\n<!-- end -->", DOC.read_text(),
                      re.S)
    assert shown is not None, f"docs/bench.md has no {tier} leaderboard block"
    assert _table(shown.group(1)) == table


def test_the_plugin_example_enters_by_module_class(tiny, monkeypatch):
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "examples" / "plugin"
                                     / "src"))
    out = tiny / "out"
    proc = cli("bench", "--out", out, "--no-progress", "--controller", "kanayama",
               "--controller", "etsmc_plugin_example:LyapunovController")
    assert proc.returncode == 0, proc.stderr
    assert "| `lyapunov` |" in (out / "leaderboard.md").read_text()
    manifest = json.loads((out / "bench.json").read_text())
    assert manifest["imported"] == ["etsmc_plugin_example:LyapunovController"]
