"""Results as tables: Result.to_dataframe, CSV and Parquet with units, CSV tables' twins."""

import json

import numpy as np
import pytest

from etsmc.export import ExportError, export_results, tables_to_parquet
from etsmc.result import Result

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
    with pytest.raises(ExportError, match="not a directory"):
        export_results(tmp_path / "missing", "csv")
