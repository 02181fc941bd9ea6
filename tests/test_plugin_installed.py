"""The plug-in example (examples/plugin), installed by pip as a user installs it, found through
its entry point and run by every command: run, check, montecarlo, tune and bench (a leaderboard
with its row).

CI installs it before the long tier and sets ``ETSMC_REQUIRE_PLUGIN=1``, under which a missing
plug-in fails the test instead of skipping it."""

import json
import os
from importlib.metadata import entry_points
from pathlib import Path

import pytest
from helpers import cli

SCENARIO = Path(__file__).parent.parent / "examples" / "plugin" / "scenario.toml"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module", autouse=True)
def _installed():
    if not any(ep.name == "lyapunov" for ep in entry_points(group="etsmc.components")):
        if os.environ.get("ETSMC_REQUIRE_PLUGIN") == "1":
            pytest.fail("ETSMC_REQUIRE_PLUGIN=1 but the plug-in example is not installed "
                        "(pip install examples/plugin)")
        pytest.skip("the plug-in example is not installed (pip install examples/plugin)")


def test_the_installed_plugin_runs_in_every_command(tmp_path):
    r = cli("run", SCENARIO, "--out", tmp_path / "run", "--no-figures")
    assert r.returncode == 0, r.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["position_error"] < 0.05
    assert cli("check", SCENARIO).returncode in (0, 4)
    r = cli("montecarlo", SCENARIO, "--runs", "4", "--out", tmp_path / "mc", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "mc" / "runs.csv").read_text().count("\n") == 5  # header + 4 runs
    pytest.importorskip("optuna")
    r = cli("tune", SCENARIO, "--trials", "4", "--out", tmp_path / "tune", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "4 complete trials" in r.stdout


def test_the_installed_plugin_enters_the_benchmark(tmp_path):
    r = cli("bench", "--suite", "quick", "--controller", "lyapunov", "--controller", "kanayama",
            "--out", tmp_path / "bench", "--no-progress")
    assert r.returncode == 0, r.stderr
    board = (tmp_path / "bench" / "leaderboard.md").read_text()
    assert "| `lyapunov` |" in board and "| `kanayama` |" in board
