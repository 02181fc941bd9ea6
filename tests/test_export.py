"""Results as tables: Result.to_dataframe, CSV and Parquet with units, CSV tables' twins."""

import json
import re

import numpy as np
import pytest

from etsmc.export import ExportError, export_results, tables_to_parquet
from etsmc.result import RESULT_FORMAT, Result, ResultError, load_result

pd = pytest.importorskip("pandas")


def _run(n=50):
    t = np.arange(n) * 0.01
    E = np.column_stack([np.exp(-t), 0.5 * np.exp(-t), 0.1 * t])
    q = np.column_stack([t, t ** 2, t])
    event = np.zeros(n, bool)
    event[::4] = True
    return Result(t=t, q=q + E, q_ref=q, E=E, V=np.ones((n, 2)), s=E[:, :2].copy(),
                  d=np.zeros((n, 2)), d_hat=np.full((n, 2), 0.1), r=np.ones((n, 2)),
                  event=event, lost=np.zeros(n, bool), dt=0.01, status="ok")


def test_to_dataframe_has_units_and_values():
    res = _run()
    df = res.to_dataframe()
    assert len(df) == len(res.t)
    for col in ("t [s]", "x [m]", "theta_ref [rad]", "E_theta [rad]", "omega [rad/s]",
                "d_hat_2 [rad/s]", "event", "lost"):
        assert col in df.columns, col
    assert np.array_equal(df["E_y [m]"].to_numpy(), res.E[:, 1])
    assert df["event"].sum() == res.event.sum()
    assert df.attrs["units"]["v [m/s]"] == "m/s" and df.attrs["dt"] == 0.01
    plain = res.to_dataframe(units_in_names=False)
    assert "E_x" in plain.columns and plain.attrs["units"]["E_x"] == "m"


def test_export_csv_and_parquet_round_trip(tmp_path):
    res = _run()
    res.save(tmp_path, events=True)
    (csv_path,) = export_results(tmp_path, "csv")
    assert csv_path == tmp_path / "result.csv"
    back = pd.read_csv(csv_path)
    assert np.allclose(back["E_x [m]"], res.E[:, 0], rtol=0, atol=0)  # full precision
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    (tmp_path / "runs.csv").write_text("run,success\n0,1\n1,0\n")
    written = export_results(tmp_path, "parquet")
    names = sorted(p.name for p in written)
    assert names == ["result.parquet", "runs.parquet"]  # not the run's own CSV exports
    table = pq.read_table(tmp_path / "result.parquet")
    assert table.schema.field("v [m/s]").metadata == {b"unit": b"m/s"}
    meta = json.loads(table.schema.metadata[b"etsmc"])
    assert meta["status"] == "ok" and meta["dt"] == 0.01
    assert np.array_equal(table.column("E_x [m]").to_numpy(), res.E[:, 0])
    assert pd.read_parquet(tmp_path / "runs.parquet")["success"].tolist() == [1, 0]
    assert [p.name for p in tables_to_parquet(tmp_path)] == ["runs.parquet"]


def test_export_errors(tmp_path):
    with pytest.raises(ExportError, match="no result to export"):
        export_results(tmp_path, "csv")
    with pytest.raises(ExportError, match="allowed: csv, parquet"):
        export_results(tmp_path, "xlsx")
    with pytest.raises(ExportError, match=f"^{re.escape(str(tmp_path / 'missing'))}: no such folder$"):
        export_results(tmp_path / "missing", "csv")
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ExportError, match=r"a_file: not a directory$"):
        export_results(tmp_path / "a_file", "csv")


def test_the_sidecar_carries_its_format_and_the_loader_checks_it(tmp_path):
    res = _run()
    res.save(tmp_path)
    meta = json.loads((tmp_path / "result.json").read_text())
    assert meta["format"] == RESULT_FORMAT and meta["steps"] == len(res.t)
    back = Result.load(tmp_path)
    assert np.array_equal(back.q, res.q) and back.dt == res.dt and back.status == "ok"
    del meta["format"]  # written before the key existed: the same layout, read as format 1
    (tmp_path / "result.json").write_text(json.dumps(meta))
    assert np.array_equal(load_result(tmp_path).E, res.E)
    (tmp_path / "result.json").write_text(json.dumps({**meta, "format": "etsmc.result/9"}))
    with pytest.raises(ResultError, match=r"result\.json: key 'format' = 'etsmc\.result/9' is "
                                          r"not the format this etsmc reads"):
        Result.load(tmp_path)


def test_a_run_without_the_optional_arrays_of_older_versions_loads(tmp_path):
    res = _run()
    res.save(tmp_path)
    with np.load(tmp_path / "result.npz") as data:
        arrays = {k: data[k] for k in data.files if k not in ("E_meas", "V_applied")}
    np.savez(tmp_path / "result.npz", **arrays)
    back = load_result(tmp_path)
    assert np.array_equal(back.E_meas, res.E) and np.array_equal(back.V_applied, res.V)


def test_one_defective_run_exports_nothing(tmp_path):
    """The runs are all read and checked before the first file is written."""
    good, bad = _run(), _run()
    good.save(tmp_path / "results", "a")
    bad.save(tmp_path / "results", "b")
    with np.load(tmp_path / "results" / "b.npz") as data:
        arrays = {k: data[k] for k in data.files}
    np.savez(tmp_path / "results" / "b.npz", **{**arrays, "q": arrays["q"][:-1]})
    with pytest.raises(ResultError, match=r"results/b\.npz: array 'q' must be shape \(50, 3\), "
                                          r"got shape \(49, 3\)$"):
        export_results(tmp_path, "csv")
    assert not list(tmp_path.rglob("*.csv"))
