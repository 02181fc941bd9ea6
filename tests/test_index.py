"""The index of an output folder lists every figure, table, metric and diagnostic."""

import json
from pathlib import Path

import numpy as np
import pytest

from etsmc import __version__, plots
from etsmc.index import MARKER, write_index
from etsmc.result import Result, write_json_atomic


def test_index_lists_everything_with_command_and_version(tmp_path):
    sub = tmp_path / "exp1"
    fig, ax = plots.plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_title("Figure 6. Posture error")
    plots.save(fig, sub / "figure06_errors_case1.png", formats="png,svg")
    (sub / "table2.md").write_text("# Table 2. Tracking performance\n\n| a |\n")
    (sub / "table2.csv").write_text("error,iae\nE_x,1.6\nE_y,2.0\n")
    write_json_atomic(sub / "diagnostics.json", {"violated": ["Theorem 1: r_0 too small"]})
    write_json_atomic(tmp_path / "metrics.json", {"E_x": {"iae": 1.0}, "diagnostics":
                                                   {"violated": [], "run": []}})
    np.savez(sub / "case1_proposed.npz", t=np.zeros(2))
    (sub / "case1_proposed.json").write_text(json.dumps({"dt": 0.01}))
    (tmp_path / "chunks").mkdir()
    (tmp_path / "chunks" / "chunk_0.csv").write_text("run\n0\n")
    written = write_index(tmp_path, command="etsmc reproduce --out x")
    assert [p.name for p in written] == ["README.md", "index.html"]
    md = (tmp_path / "README.md").read_text()
    page = (tmp_path / "index.html").read_text()
    assert md.startswith(MARKER) and page.startswith(MARKER)
    for text in (md, page):
        assert "etsmc reproduce --out x" in text and __version__ in text
        assert "figure06_errors_case1" in text and "Figure 6. Posture error" in text
        assert "Table 2. Tracking performance" in text and "2 rows; columns: error, iae" in text
        assert "Theorem 1: r_0 too small" in text and "1 violated condition(s) or finding(s)" in text
        assert "case1_proposed" in text and "chunks/" in text
        assert "chunk_0" not in text
    assert "<img src='exp1/figure06_errors_case1.png'" in page
    assert "(<exp1/figure06_errors_case1.svg>)" in md


def test_index_never_overwrites_a_foreign_readme(tmp_path):
    (tmp_path / "README.md").write_text("# my project\n")
    written = write_index(tmp_path)
    assert [p.name for p in written] == ["index.html"]
    assert (tmp_path / "README.md").read_text() == "# my project\n"
    assert [p.name for p in write_index(tmp_path)] == ["index.html"]  # its own is rewritten


def test_saved_runs_are_described_from_the_validated_run(tmp_path):
    n = 11
    t = np.arange(n) * 0.1
    z2, z3 = np.zeros((n, 2)), np.zeros((n, 3))
    Result(t=t, q=z3, q_ref=z3, E=z3, V=z2, s=z2, d=z2, d_hat=z2, r=z2,
           event=np.ones(n, bool), lost=np.zeros(n, bool), dt=0.1).save(tmp_path / "runs", "ok")
    (tmp_path / "runs" / "broken.npz").write_bytes(b"PK\x03\x04 cut short")
    (tmp_path / "runs" / "broken.json").write_text((tmp_path / "runs" / "ok.json").read_text())
    write_index(tmp_path)
    md = (tmp_path / "README.md").read_text()
    assert "**ok** ([npz](<runs/ok.npz>), [json](<runs/ok.json>)): saved run: ok, 11 instants of " \
           "0.1 s (1 s)" in md
    assert "**broken** ([npz](<runs/broken.npz>), [json](<runs/broken.json>)): saved run that " \
           "cannot be read: broken.npz: not a readable NPZ archive (truncated or corrupted" in md


def _metrics_json() -> dict:
    """A run's metrics.json as etsmc run writes it (every metric at its place), with the
    diagnostics records of :func:`etsmc.simulate.attach_diagnostics`."""
    from etsmc.metrics import METRICS, nest

    values = {m.key: (7 if m.count else 0.5) for m in METRICS}
    values.update(position_error=0.0148, iae=3.965, settling_time=None, time_saturated=0.0,
                  transmissions=2379)
    return {**nest(values), "status": "ok", "diagnostics": {
        "violated": [{"key": "theorem1.kappa1", "equation": "Theorem 1",
                      "warning": "Theorem 1: observer gain violated: required kappa_1 > 76.6"}],
        "run": [{"key": "run.dhat", "message": "disturbance estimate far outside Assumption 3",
                 "degrades": False}]}}


def test_index_shows_key_metrics_with_units_and_diagnostics_as_text(tmp_path):
    write_json_atomic(tmp_path / "metrics.json", _metrics_json())
    write_json_atomic(tmp_path / "exp2" / "metrics.json", {"sign": {"nath_et": {
        "max_abs_error": {"E_x": 0.0428}, "events": 2159}}})
    fig, ax = plots.plt.subplots()
    ax.plot([0, 1])
    plots.set_title(fig, r"Figure 1. Transition function $\Psi(x)$ (2.5)")
    plots.save(fig, tmp_path / "psi.png", formats="png,svg")
    write_index(tmp_path)
    md = (tmp_path / "README.md").read_text()
    page = (tmp_path / "index.html").read_text()
    for text in (md, page):
        # the key metrics of etsmc.metrics, each with its unit (old: no value at all)
        assert ("this run: status ok; position_error 0.0148 m, max_x 0.5 m, max_y 0.5 m, "
                "max_theta 0.5 rad, iae 3.965 m s, settling_time undefined, energy 0.5, "
                "transmissions 2379, lost 7") in text
        assert "sign/nath_et: transmissions 2159, max_abs_error.E_x 0.0428" in text
        # one line per violated condition and finding, as the checks word them (old: a dict)
        assert "Theorem 1: observer gain violated: required kappa_1 &gt; 76.6" in text or \
            "Theorem 1: observer gain violated: required kappa_1 > 76.6" in text
        assert "disturbance estimate far outside Assumption 3" in text
        assert "{'key'" not in text and "{&#x27;key&#x27;" not in text
        # titles without mathtext (old: $\Psi(x)$)
        assert "Figure 1. Transition function Ψ(x) (2.5)" in text and "$" not in text.split(
            "Made by")[1].split("(2.5)")[0]


def test_index_of_a_tuning_study(tmp_path):
    head = ("number,state,controller.beta1,trigger.delta,mean_transmissions,max_position_error,"
            "feasible,violation\n")
    (tmp_path / "front.csv").write_text(head + "62,COMPLETE,8.7,0.0089,2800.0,0.006223,True,0.0\n")
    (tmp_path / "trials.csv").write_text(head + "62,COMPLETE,8.7,0.0089,2800.0,0.006223,True,0.0\n"
                                         "63,COMPLETE,1.0,0.02,1000.0,0.3,False,0.2\n")
    write_json_atomic(tmp_path / "reference.json", {"article": {
        "params": {}, "values": [2359.0, 0.01587], "summary": {},
        "margins": {"limit.max_max_theta": 0.0917, "success": 0.0}}})
    write_json_atomic(tmp_path / "tune.json", {"scenario": "s", "text": "", "storage": "x"})
    (tmp_path / "points").mkdir()
    (tmp_path / "points" / "front_00.toml").write_text(
        'name = "s_front_00"\ndescription = "s tuned (trial 62): mean_transmissions = 2800"\n')
    write_index(tmp_path, command="etsmc tune s --out x")
    md = (tmp_path / "README.md").read_text()
    assert "trial 62: mean_transmissions 2800, max_position_error 0.006223 m" in md
    assert ("article: infeasible (misses limit.max_max_theta by 0.0917); mean_transmissions "
            "2359, max_position_error 0.01587 m") in md
    assert "**front_00.toml** ([toml](<points/front_00.toml>)): scenario file: s tuned (trial " \
           "62): mean_transmissions = 2800" in md
    assert "the tuning study's scenario and storage" in md


@pytest.mark.slow  # a tuning study, however small
def test_etsmc_tune_writes_the_index(tmp_path):
    pytest.importorskip("optuna")
    from helpers import cli

    scenario = (Path(__file__).parent.parent / "src/etsmc/scenarios/tune_exp1.toml").read_text()
    scenario = (scenario.replace("duration = 60.0", "duration = 3.0")
                .replace("steady_start = 30.0", "steady_start = 1.5").replace("runs = 50", "runs = 1")
                .replace("population = 20", "population = 2")
                .replace("min_success = 1.0", "min_success = 0.0").replace("max = 1.6e-4", "max = 10.0"))
    (tmp_path / "s.toml").write_text(scenario)
    out = tmp_path / "study"
    p = cli("tune", tmp_path / "s.toml", "--trials", "2", "--out", out, "--no-progress")
    assert p.returncode in (0, 4), p.stderr
    md = (out / "README.md").read_text()  # old: no index
    assert md.startswith(MARKER) and "etsmc tune" in md and "front" in md
    assert "reference.json" in md and (out / "index.html").exists()
