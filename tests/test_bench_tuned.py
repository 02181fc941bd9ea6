"""Tuned variants of the benchmark (etsmc.bench.tuned): the knee of a study's front, the shipped
v1/tuned.toml and its provenance."""

from __future__ import annotations

import subprocess
import sys

import pytest
from helpers import cli
from test_bench import _one_line_error, tiny  # noqa: F401  (the fixture, used by name)

from etsmc.bench import load_suite
from etsmc.bench import suite as suite_mod
from etsmc.bench.tuned import knee


def test_the_knee_is_the_point_nearest_the_ideal_one_after_scaling():
    front = [{"number": 1, "a": 0.0, "b": 10.0}, {"number": 2, "a": 2.0, "b": 3.0},
             {"number": 3, "a": 3.0, "b": 2.0}, {"number": 4, "a": 10.0, "b": 0.0}]
    # scaled to [0, 1]: (0, 1), (0.2, 0.3), (0.3, 0.2), (1, 0): 2 and 3 tie at sqrt(0.13)
    got = knee(front, [("a", "minimize"), ("b", "minimize")])
    assert got["number"] == 2  # the tie goes to the better first objective
    # maximising b mirrors it: (0, 0), ... the first point is then ideal in both
    assert knee(front, [("a", "minimize"), ("b", "maximize")])["number"] == 1
    # two points (a front of two): both at distance 1, the better first objective wins
    two = [{"number": 80, "t": 13064.0, "e": 0.0149}, {"number": 116, "t": 12989.0, "e": 0.0154}]
    assert knee(two, [("t", "minimize"), ("e", "minimize")])["number"] == 116


def test_the_shipped_tuned_entries_hold_their_sources_values():
    s = load_suite("v1")
    tuned = {n: e for n, e in s.entries.items() if e.source is not None}
    assert set(tuned) == {"proposed@tune_exp1", "proposed_et@tune_exp2", "fsmc@tune_exp1_fsmc"}
    for name, entry in tuned.items():
        assert name == f"{name.split('@')[0]}@{entry.source.study}"
        assert entry.source.point == "knee"
        assert entry.source.command == (f"etsmc tune {entry.source.study} --out "
                                        f"out/{entry.source.study} --workers 2")
        sections = {"controller": entry.controller, "observer": entry.observer,
                    "trigger": entry.trigger, "surface": entry.surface}
        for key, value in entry.source.values.items():
            section, field = key.split(".")
            got = sections[section][field]
            assert (got if not isinstance(got, list) else got[0]) == value, (name, key)
            if isinstance(got, list):
                assert got == [value, value], (name, key)  # a pair key sets both entries
        # a task's scenario of the entry has the tuned surface over the suite's base
        data, sc = s.tasks("quick")[0].scenario(name, entry)
        assert data["surface"]["xi"] == s.base["surface"]["xi"]
        if "surface.lam" in entry.source.values:
            assert sc.surface.lam == entry.source.values["surface.lam"]


def test_a_tuned_file_that_redefines_an_entry_is_refused(tiny):  # noqa: F811
    (tiny / "suites" / "v1" / suite_mod.TUNED_FILE).write_text(
        '[entries.kanayama]\ncontroller = { kind = "kanayama" }\n')
    line = _one_line_error(cli("bench", "--out", tiny / "out", "--no-progress"))
    assert "tuned.toml redefines the entries kanayama" in line


@pytest.mark.slow
def test_the_shipped_tuned_entry_is_what_its_study_gives(tmp_path):
    """Run the quickest of the studies (tune_exp1_fsmc, about 45-95 s here) by the command the
    entry records and write its variant: the same table as the shipped one."""
    entry = load_suite("v1").entries["fsmc@tune_exp1_fsmc"]
    study = tmp_path / "out" / "tune_exp1_fsmc"
    proc = cli(*entry.source.command.split()[1:-4], "--out", study, "--workers", "2",
               "--no-progress")
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "tuned.toml"
    done = subprocess.run([sys.executable, "-m", "etsmc.bench.tuned", f"{study}:fsmc",
                           "--out", str(out)], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    import tomllib

    made = tomllib.loads(out.read_text())["entries"]["fsmc@tune_exp1_fsmc"]
    assert made == entry.model_dump(mode="json")
