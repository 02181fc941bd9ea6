"""Experiment 1 end to end: files, shapes, regression values, agreement with Table 2."""

import json
from pathlib import Path

import pytest

from etsmc.experiments import article_values, exp1

REGRESSION = Path(__file__).parent / "regression" / "exp1_metrics.json"


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    directory = tmp_path_factory.mktemp("repro")
    exp1.reproduce(directory, log=lambda _: None)
    return directory / "exp1"


def test_reproduce_writes_every_file(out):
    for name in ("metrics.json", "table2.md", "table2.csv", "table3.md", "table3.csv",
                 "ablation.md", "ablation.csv", "claims.md", "figure01_psi.png",
                 "figure02_psi_derivative.png"):
        assert (out / name).stat().st_size > 0
    for n, key, case in [(4, "position", 1), (5, "position", 2), (6, "errors", 1),
                         (7, "errors", 2), (8, "sliding", 1), (9, "sliding", 2),
                         (10, "inputs", 1), (11, "inputs", 2), (12, "estimation", 1),
                         (13, "estimation", 2)]:
        assert (out / f"figure{n:02d}_{key}_case{case}.png").stat().st_size > 0


def test_metrics_json_shape(out):
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"case1", "case2"}
    for case in metrics.values():
        assert set(case) == {"proposed", "fsmc_do1", "fc_do2"}
        for entry in case.values():
            assert set(entry) == {"E_x", "E_y", "E_theta", "energy"}
            for err in ("E_x", "E_y", "E_theta"):
                assert set(entry[err]) == {"iae", "max", "settling_time", "settled"}
                assert isinstance(entry[err]["iae"], float) and isinstance(entry[err]["max"], float)
                assert isinstance(entry[err]["settled"], bool)
                assert (entry[err]["settling_time"] is None) == (not entry[err]["settled"])


def test_tables_show_article_values_beside_ours(out):
    text = (out / "table2.md").read_text()
    assert "| E_x | Proposed controller |" in text and "| 1.665 |" in text and "29.79" in text
    for label, published in (("FSMC+Do1", "| 2.603 |"), ("FC+Do2", "| 1.972 |")):
        assert f"| E_y | {label} |" in text and published in text


def test_ablation_covers_every_pair(out):
    import csv

    rows = list(csv.DictReader((out / "ablation.csv").open()))
    pairs = {(r["case"], r["variant"]) for r in rows}
    from etsmc.experiments.exp1 import ablation_variants

    assert len(pairs) == 2 * len(ablation_variants()) >= 2 * 4 * 4
    assert ("case2", "fc+none") in pairs and ("case1", "fsmc_bl+do2") in pairs
    # a run that finished but left Remark 8's set (or whose observer broke down) is degraded
    assert all(r["status"] in ("ok", "degraded") for r in rows)
    assert all(r["status"] == "ok" for r in rows if r["variant"] == "proposed+adaptive")
    claims = (out / "claims.md").read_text()
    assert claims.count("| holds |") + claims.count("| partly |") + claims.count(
        "| does not hold |") == 11


def test_regression_values(out):
    """Metrics equal the checked-in values produced by ``tests/regression/regenerate.py``."""
    metrics = json.loads((out / "metrics.json").read_text())
    expected = json.loads(REGRESSION.read_text())
    for case, ctrls in expected.items():
        for ctrl, entry in ctrls.items():
            got = metrics[case][ctrl]
            assert got["energy"] == pytest.approx(entry["energy"], rel=1e-6)
            for err in ("E_x", "E_y", "E_theta"):
                for key, val in entry[err].items():
                    if val is None:
                        assert got[err][key] is None
                    else:
                        assert got[err][key] == pytest.approx(val, rel=1e-6, abs=1e-12)


def test_case1_agrees_with_table_2(out):
    """Acceptance criterion of the reproduction (tolerances stated in the README)."""
    ours = json.loads((out / "metrics.json").read_text())["case1"]["proposed"]
    art = article_values()["exp1"]["case1"]["proposed"]
    assert ours["E_x"]["iae"] == pytest.approx(art["E_x"]["iae"], rel=0.10)
    assert abs(ours["E_x"]["settling_time"] - art["E_x"]["settling_time"]) <= 1.0
    assert abs(ours["E_y"]["settling_time"] - art["E_y"]["settling_time"]) <= 1.0
    assert ours["E_x"]["max"] < 1e-3
