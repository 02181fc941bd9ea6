"""Results and tables as CSV or Parquet files, for pandas, R, spreadsheets or DuckDB.

- A run (``STEM.npz`` + ``STEM.json``, :class:`etsmc.result.Result`) becomes ``STEM.csv`` or
  ``STEM.parquet``: one row per logged instant, one column per quantity, the unit in the column
  name (``"E_x [m]"``, see :meth:`~etsmc.result.Result.to_dataframe`). A Parquet file also
  holds each column's unit in its field metadata and the run's ``dt``, status and etsmc version
  in the file's metadata (key ``etsmc``).
- With ``parquet``, every CSV table of the folder (Monte Carlo ``runs.csv``, the trade-off and
  channel studies, Tables 2-3, tuning tables) gets a Parquet twin with the same columns.

pandas and pyarrow are optional: ``pip install 'etsmc[tables]'``.
"""

from __future__ import annotations

import json
from pathlib import Path

from etsmc.result import atomic_path, load_result, record_outputs

FORMATS = ("csv", "parquet")


class ExportError(ValueError):
    """A folder with nothing to export, an unknown format or a missing optional package."""


def _pandas():
    try:
        import pandas as pd
    except ImportError:
        raise ExportError("export needs pandas: pip install 'etsmc[tables]'") from None
    return pd


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ExportError("--format parquet needs pyarrow: pip install 'etsmc[tables]'") from None
    return pa, pq


def result_stems(directory: Path) -> list[Path]:
    """``STEM`` paths of the runs saved in ``directory`` and in its ``results/`` folder: every
    ``STEM.npz`` with a ``STEM.json`` beside it."""
    stems = []
    for folder in (directory, directory / "results"):
        if folder.is_dir():
            stems += [p.with_suffix("") for p in sorted(folder.glob("*.npz"))
                      if p.with_suffix(".json").is_file()]
    return stems


def write_frame(df, path: Path, fmt: str, metadata: dict | None = None) -> Path:
    """Write ``df`` to ``path`` atomically as CSV or Parquet; Parquet keeps ``df.attrs["units"]``
    in each field's metadata (``unit``) and ``metadata`` under the file's ``etsmc`` key."""
    if fmt == "csv":
        with atomic_path(path) as tmp:
            df.to_csv(tmp, index=False)
        return path
    pa, pq = _pyarrow()
    table = pa.Table.from_pandas(df, preserve_index=False)
    units = df.attrs.get("units", {})
    fields = [f.with_metadata({"unit": units[f.name]}) if units.get(f.name) else f
              for f in table.schema]
    meta = dict(table.schema.metadata or {})
    meta[b"etsmc"] = json.dumps(metadata or {}, default=str).encode()
    table = table.cast(pa.schema(fields, metadata=meta))
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def export_results(directory: str | Path, fmt: str = "csv",
                   out: str | Path | None = None) -> list[Path]:
    """Write every run of ``directory`` (see :func:`result_stems`) as ``fmt`` into ``out``
    (default: beside the run), and with ``parquet`` every CSV table of ``directory`` too.
    Returns the files written; :class:`ExportError` for a folder with nothing to export.

    Every run is read and validated (:func:`etsmc.result.load_result`) before anything is
    written: a folder with one defective run raises its :class:`etsmc.result.ResultError` and
    writes nothing."""
    if fmt not in FORMATS:
        raise ExportError(f"format {fmt!r} not supported; allowed: {', '.join(FORMATS)}")
    directory = Path(directory)
    if not directory.exists():
        raise ExportError(f"{directory}: no such folder")
    if not directory.is_dir():
        raise ExportError(f"{directory}: not a directory")
    _pandas()
    if fmt == "parquet":
        _pyarrow()
    stems = result_stems(directory)
    tables = sorted(p for p in directory.rglob("*.csv") if not _is_export(p, stems)
                    and "chunks" not in p.relative_to(directory).parts)
    if not stems and not (fmt == "parquet" and tables):
        raise ExportError(f"{directory}: no result to export (no STEM.npz with STEM.json"
                          + (", no CSV table" if fmt == "parquet" else "") + ")")
    runs = [load_result(stem.parent, stem.name) for stem in stems]
    written = []
    for stem, res in zip(stems, runs, strict=True):
        df = res.to_dataframe()
        target = _target(stem, directory, out).with_suffix(f".{fmt}")
        written.append(write_frame(df, target, fmt, {k: v for k, v in df.attrs.items()
                                                     if k != "units"}))
    if fmt == "parquet":
        pd = _pandas()
        for csv_path in tables:
            df = pd.read_csv(csv_path)
            target = _target(csv_path.with_suffix(""), directory, out).with_suffix(".parquet")
            written.append(write_frame(df, target, fmt, {"source": csv_path.name}))
    if out is None:  # beside each run: the run's own exports, which a new run there replaces
        for folder in {p.parent for p in written}:
            record_outputs(folder, [p for p in written if p.parent == folder])
    return written


def tables_to_parquet(directory: str | Path) -> list[Path]:
    """Parquet twins of the CSV tables of ``directory`` (not of its subfolders, nor a run's own
    CSV exports); ``[]`` when pandas or pyarrow is not installed."""
    try:
        pd = _pandas()
        _pyarrow()
    except ExportError:
        return []
    directory = Path(directory)
    stems = result_stems(directory)
    out = []
    for csv_path in sorted(p for p in directory.glob("*.csv") if not _is_export(p, stems)):
        out.append(write_frame(pd.read_csv(csv_path), csv_path.with_suffix(".parquet"),
                               "parquet", {"source": csv_path.name}))
    return out


def _is_export(path: Path, stems: list[Path]) -> bool:
    """A CSV that is an export of a run (``STEM.csv``) or its events (``STEM_events.csv``)."""
    base = path.with_suffix("")
    return any(base == s or base == s.with_name(f"{s.name}_events") for s in stems)


def _target(stem: Path, directory: Path, out: str | Path | None) -> Path:
    if out is None:
        return stem
    return Path(out) / stem.relative_to(directory)
