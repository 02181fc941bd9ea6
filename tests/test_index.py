"""The index of an output folder lists every figure, table, metric and diagnostic."""

import json

import numpy as np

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
        assert "Theorem 1: r_0 too small" in text and "1 violated condition(s)" in text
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
