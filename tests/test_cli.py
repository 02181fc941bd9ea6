"""The command line: exit statuses, one-line errors, partial results on divergence."""

import json
import subprocess
import sys

import numpy as np
from helpers import cli as etsmc

from etsmc.result import Result


def test_run_writes_result_metrics_and_figures(tmp_path):
    """Through a real process, as a user runs it (the other tests run the commands in-process,
    :func:`helpers.cli`)."""
    p = subprocess.run([sys.executable, "-m", "etsmc.cli", "run", "exp1_case1", "--out",
                        str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    for name in ("result.npz", "result.json", "result_events.csv", "metrics.json", "errors.png",
                 "inputs.png"):
        assert (tmp_path / name).exists()
    meta = json.loads((tmp_path / "result.json").read_text())
    assert meta["status"] == "ok" and meta["etsmc_version"]
    assert meta["config"]["controller"]["beta"] == [3.0, 3.0]
    res = Result.load(tmp_path)
    assert res.E.shape == (6001, 3) and res.r.shape == (6001, 2)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    from etsmc.metrics import METRICS

    assert set(metrics) == {m.json[0] for m in METRICS} | {"status", "diagnostics"}
    assert metrics["energy_applied"] == metrics["energy"]  # the ideal actuator
    assert metrics["actuator"]["saturated_time"] == 0.0  # the ideal actuator
    assert metrics["transmissions"]["events"] == 6001 == metrics["transmissions"]["continuous"]
    assert "event_times" not in metrics["transmissions"]  # per-event data: result_events.csv
    assert metrics["status"] == "ok" and metrics["diagnostics"]["run"] == []
    # the article's observer gains violate Theorem 1's condition: said before the run
    assert "theorem1.kappa1" in {v["key"] for v in metrics["diagnostics"]["violated"]}
    assert "Theorem 1" in p.stderr


def test_bad_input_exit_2_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[surface]\nxi = 1.5\n")
    p = etsmc("run", str(bad), "--out", str(tmp_path / "o"))
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "bad.toml" in p.stderr and "surface.xi" in p.stderr
    assert "Traceback" not in p.stderr
    p = etsmc("run", str(tmp_path / "missing.toml"))
    assert p.returncode == 2 and "file not found" in p.stderr
    p = etsmc("reproduce", "exp9", "--out", str(tmp_path))
    assert p.returncode == 2 and "unknown experiment" in p.stderr


def test_divergence_exit_3_keeps_partial_result(tmp_path):
    sc = tmp_path / "div.toml"
    # A step ten times the article's destabilises the sampled loop; the run stops at the
    # error bound and what it computed up to then is still written.
    sc.write_text("[robot]\ninitial_pose = [-1.0, -1.0, 0.0]\n"
                  "[simulation]\nmax_error = 10.0\ndt = 0.1\nduration = 30.0\n")
    p = etsmc("run", str(sc), "--out", str(tmp_path / "o"), "--no-figures")
    assert p.returncode == 3, p.stderr
    assert "diverged" in p.stderr
    res = Result.load(tmp_path / "o")
    assert res.status == "diverged" and 1 < len(res.t) < 301
    assert np.all(np.isfinite(res.E))
    assert np.max(np.abs(res.E[-1, :2])) > 10.0


def test_usage_errors_are_one_line(tmp_path):
    for args in (("run",), ("run", "exp1_case1", "--bogus"), ("montecarlo", "x", "--runs", "0"),
                 ("nosuchcommand",), ("check",)):
        p = etsmc(*args)
        assert p.returncode == 2, args
        assert p.stderr.count("\n") == 1 and p.stderr.startswith("etsmc: error: "), p.stderr
        assert "Traceback" not in p.stderr


def test_version_schema_and_scenarios(tmp_path):
    from etsmc import __version__

    p = subprocess.run([sys.executable, "-m", "etsmc.cli", "--version"], capture_output=True,
                       text=True)
    assert p.returncode == 0 and p.stdout.strip() == f"etsmc {__version__}"
    p = etsmc("schema", "--out", str(tmp_path / "schema.json"))
    assert p.returncode == 0
    schema = json.loads((tmp_path / "schema.json").read_text())
    assert {"simulation", "controller", "trigger"} <= set(schema["properties"])
    p = etsmc("scenarios")
    assert p.returncode == 0 and "exp1_case1" in p.stdout and "exp1_case1.toml" in p.stdout
    p = etsmc("scenarios", "--copy", "exp2_proposed_et", str(tmp_path))
    assert p.returncode == 0
    copied = tmp_path / "exp2_proposed_et.toml"
    assert "delta" in copied.read_text()
    p = etsmc("scenarios", "--copy", "exp2_proposed_et", str(tmp_path))
    assert p.returncode == 2 and "already exists" in p.stderr
    p = etsmc("scenarios", "--copy", "nope", str(tmp_path))
    assert p.returncode == 2 and "no shipped scenario" in p.stderr
    p = etsmc("montecarlo", "--help")
    assert "[montecarlo]" in p.stdout


def test_unwritable_output_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = etsmc("run", "exp1_case1", "--out", str(blocker / "sub"), "--no-figures")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    p = etsmc("run", "exp1_case1", "--out", str(blocker), "--no-figures")
    assert p.returncode == 2 and "not a directory" in p.stderr


def test_full_disk_is_one_line(tmp_path, monkeypatch):
    """A write that fails half-way (disk full) is one line and exit 2, not a traceback."""
    import errno

    from typer.testing import CliRunner

    from etsmc import cli, result

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(result.Result, "save", full)
    out = CliRunner().invoke(cli.app, ["run", "exp1_case1", "--out", str(tmp_path), "--no-figures"])
    assert out.exit_code == 2
    assert "No space left on device" in out.output and "Traceback" not in out.output


def test_a_steady_window_after_the_run_is_said(tmp_path):
    """A run shorter than ``metrics.steady_start`` has no steady-state error: ``etsmc run`` and
    ``etsmc montecarlo`` say so before running instead of printing ``MAX -`` and a 0 % success
    rate without a reason."""
    path = tmp_path / "short.toml"
    path.write_text('name = "short"\n[simulation]\nduration = 5.0\n[montecarlo]\n'
                    '[[montecarlo.vary]]\nkey = "controller.k"\nlow = 0.5\nhigh = 2.0\n')
    for args in (["run", str(path), "--out", str(tmp_path / "r"), "--no-figures"],
                 ["montecarlo", str(path), "--runs", "4", "--out", str(tmp_path / "m"),
                  "--no-progress"]):
        r = etsmc(*args)
        assert r.returncode == 0, r.stderr
        assert ("metrics.steady_start = 30 s is after the end of the run (5 s)" in r.stderr), args
    # every run's steady-state error undefined, near-equal energies: the figures are still drawn
    assert (tmp_path / "m" / "histograms.png").exists()
