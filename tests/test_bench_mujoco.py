"""The MuJoCo tier of the benchmark (etsmc bench --suite mujoco): refused in one line without the
extra, scored on the MuJoCo plant with it."""

from __future__ import annotations

import json
import sys

import pytest
from helpers import cli
from test_bench import _one_line_error

from etsmc.bench import load_suite


def test_the_mujoco_tier_without_mujoco_is_refused_in_one_line_naming_the_extra(tmp_path,
                                                                               monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    out = tmp_path / "out"
    line = _one_line_error(cli("bench", "--suite", "mujoco", "--controller", "kanayama",
                               "--out", out, "--no-progress"))
    assert "--suite mujoco: task circle-mujoco:" in line
    assert "pip install 'etsmc[mujoco]'" in line
    assert not (out / "results").exists()


def test_the_mujoco_tier_is_small_and_every_task_is_on_the_mujoco_plant():
    s = load_suite("v1")
    tasks = s.tasks("mujoco")
    assert len(tasks) * s.tiers["mujoco"].poses <= 8
    for task in tasks:
        _, sc = task.scenario("kanayama", s.entries["kanayama"])
        assert sc.plant.kind == "mujoco" and getattr(sc.plant, "stepped", False), task.name


@pytest.mark.slow
def test_the_mujoco_tier_runs_on_the_mujoco_plant(tmp_path):
    pytest.importorskip("mujoco")
    out = tmp_path / "out"
    proc = cli("bench", "--suite", "mujoco", "--controller", "kanayama", "--controller",
               "proposed", "--out", out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    for path in (out / "results").rglob("*.json"):
        rec = json.loads(path.read_text())
        assert rec["error"] is None and len(rec["rows"]) == 2, path
    # the MuJoCo runs are not the kinematic plant's: the same task on the kinematic plant
    # differs (the wheels' dynamics and contact)
    rec = json.loads((out / "results" / "kanayama" / "circle-mujoco.json").read_text())
    col = rec["columns"].index("rms_position_error")
    kin = tmp_path / "kin"
    assert cli("bench", "--suite", "quick", "--controller", "kanayama", "--out", kin,
               "--no-progress").returncode == 0
    ref = json.loads((kin / "results" / "kanayama" / "circle-nominal.json").read_text())
    assert [r[col] for r in rec["rows"]] != [r[ref["columns"].index("rms_position_error")]
                                              for r in ref["rows"][:2]]
