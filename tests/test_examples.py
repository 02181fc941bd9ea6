"""The scripts in examples/ run (shortened), as a user runs them."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

import etsmc

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("scenario", ["exp1_case1", "mujoco_circle"])
def test_robot_loop_runs_in_real_time(scenario, tmp_path, capsys):
    if scenario == "mujoco_circle":
        pytest.importorskip("mujoco")
    state = tmp_path / "state.json"
    report = load("robot_loop").main(["--scenario", scenario, "--duration", "0.3",
                                      "--save-state", str(state)])
    assert report["steps"] == 30 and report["events"] == 30
    assert all(math.isfinite(e) for e in report["final_error"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == report
    tracker = etsmc.Tracker.from_scenario(etsmc.load_scenario(scenario).replace(
        **{"simulation.duration": 0.3}))
    tracker.restore(json.loads(state.read_text()))  # a restart picks up where the loop stopped
    assert tracker.steps == 30
