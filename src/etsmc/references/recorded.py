"""A recorded path: ``t, x, y[, theta]`` rows of a CSV file, smoothed by a spline.

File format: comma-separated numbers, one sample a row, times in s (strictly increasing; the path
starts at the first row's time, shifted to ``t = 0``), positions in m, the optional heading in rad.
An optional header row ``t,x,y`` or ``t,x,y,theta``; blank lines and lines starting with ``#`` are
skipped. Every row has the same number of columns.

The positions are smoothed with scipy's :func:`~scipy.interpolate.make_splprep` (a parametric
smoothing spline of ``degree`` 5 by default, ``x`` and ``y`` sharing one knot vector, ``u`` the
recorded times) with FITPACK's smoothing condition ``sum |p_i - p(t_i)|^2 <= s``, ``s = 2 N
smoothing^2``: ``smoothing`` is the standard deviation of the recording's position noise per
coordinate (m), ``0`` interpolates the rows exactly. Pose and rates are then the spline's own
(:mod:`etsmc.references.spline`). A ``theta`` column is not smoothed: it picks the heading's branch
(``theta_r(0)``) and is checked against the direction of travel (``heading_tolerance``; the
robot drives forwards).

A path relative to the scenario file is the caller's job: ``file`` is resolved against the
validation context's ``base_dir`` (``TypeAdapter(...).validate_python(data, context={"base_dir":
...})``, which :mod:`etsmc.config` passes), else against the working directory, and stored
absolute. A simulation longer than the recording is refused (:meth:`CsvReference.check_horizon`).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import math
from functools import cached_property
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationInfo, model_validator
from pydantic.dataclasses import dataclass

from etsmc._memo import by_data
from etsmc.components import register
from etsmc.params import STRICT, NonNegative, Positive
from etsmc.references.base import (
    FITS_KEPT,
    MAX_EXTENT,
    ReferenceInputError,
    ReferenceKind,
    data_key,
    horizon_error,
    read_only,
)
from etsmc.references.spline import SplinePath

MAX_CSV_BYTES = 50_000_000
"""Largest recorded-path file, bytes."""
MAX_ROWS = 5_000
"""Most data rows of a recorded path (250 s at 20 Hz): FITPACK's smoothing spline places its knots
in a time that grows with the square of the rows (1.5 s for 4,800 rows, 7.8 s for 9,600 on the
shared 2-core machine), so a longer recording is refused as soon as its row count passes this,
before any fitting, rather than fitted for minutes."""
MIN_ROWS = 8
"""Fewest data rows of a recorded path."""
HEADERS = (("t", "x", "y"), ("t", "x", "y", "theta"))


@dataclasses.dataclass(frozen=True)
class Recording:
    """The parsed rows: ``data`` of shape ``(N, 3)`` or ``(N, 4)``, ``lines`` their line numbers."""

    path: Path
    data: np.ndarray
    lines: np.ndarray


def read_recording(path: str | Path, max_gap: float = 5.0) -> Recording:
    """Read and check a recorded path (module docstring for the format).

    Raises :class:`ReferenceInputError`, one line naming the file and the line: a missing or
    unreadable file, a cell that is not a number, NaN or infinity, a wrong number of columns, too
    few rows, times not strictly increasing, or a step longer than ``max_gap`` times the median.
    """
    path = Path(path)
    return parse_recording(path, _read_bytes(path), max_gap)


def _read_bytes(path: Path) -> bytes:
    """The bytes of a recorded path; a one-line :class:`ReferenceInputError` naming the file
    when it is missing, a directory, too large or unreadable."""
    at = f"reference.file: {path}"
    try:
        if path.is_dir():
            raise ReferenceInputError(f"{at}: is a directory, not a CSV file")
        size = path.stat().st_size
        if size > MAX_CSV_BYTES:
            raise ReferenceInputError(f"{at}: {size:,} bytes, larger than the {MAX_CSV_BYTES:,} "
                                      "allowed for a recorded path")
        return path.read_bytes()
    except FileNotFoundError:
        raise ReferenceInputError(f"{at}: file not found") from None
    except OSError as exc:
        raise ReferenceInputError(f"{at}: cannot read ({exc.strerror or exc})") from None


def parse_recording(path: Path, raw: bytes, max_gap: float = 5.0) -> Recording:
    """The checked rows of ``raw``, the bytes of the recorded path ``path``
    (:func:`read_recording`, which reads them); its arrays read-only."""
    at = f"reference.file: {path}"
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ReferenceInputError(f"{at}: not UTF-8 text") from None
    rows, lines, width, header = [], [], None, None
    for lineno, cells in enumerate(csv.reader(io.StringIO(text)), start=1):
        cells = [c.strip() for c in cells]
        if not any(cells) or cells[0].startswith("#"):
            continue
        if width is None and header is None and tuple(c.lower() for c in cells) in HEADERS:
            header = tuple(c.lower() for c in cells)
            width = len(cells)
            continue
        if width is None:
            width = len(cells)
        if len(cells) != width or width not in (3, 4):
            want = f"{width}" if width in (3, 4) and len(cells) != width else "3 or 4"
            raise ReferenceInputError(f"{at}: line {lineno}: {len(cells)} column(s), expected "
                                      f"{want} (t, x, y[, theta])")
        names = header or HEADERS[width - 3]
        values = []
        for name, cell in zip(names, cells, strict=True):
            try:
                x = float(cell)
            except ValueError:
                raise ReferenceInputError(f"{at}: line {lineno}: {name} = {cell!r} is not a "
                                          "number") from None
            if not math.isfinite(x):
                raise ReferenceInputError(f"{at}: line {lineno}: {name} = {cell} is not a "
                                          "finite number")
            if name != "t" and abs(x) > MAX_EXTENT:
                raise ReferenceInputError(f"{at}: line {lineno}: {name} = {cell} is beyond the "
                                          f"{MAX_EXTENT:g} {'rad' if name == 'theta' else 'm'} "
                                          "a reference may reach")
            values.append(x)
        rows.append(values)
        lines.append(lineno)
        if len(rows) > MAX_ROWS:
            raise ReferenceInputError(
                f"{at}: more than {MAX_ROWS:,} data rows (line {lineno}), the most a recorded "
                "path may have (its smoothing spline's fit grows with the square of the rows); "
                "resample it (every k-th row) or cut it to the stretch the run needs")
    if len(rows) < MIN_ROWS:
        raise ReferenceInputError(f"{at}: {len(rows)} data row(s), a recorded path needs at "
                                  f"least {MIN_ROWS}")
    data, lines = np.array(rows), np.array(lines)
    dt = np.diff(data[:, 0])
    bad = np.flatnonzero(~(dt > 0.0))
    if bad.size:
        i = int(bad[0]) + 1
        raise ReferenceInputError(
            f"{at}: line {lines[i]}: t = {data[i, 0]:g} does not follow t = {data[i - 1, 0]:g} "
            f"of line {lines[i - 1]}; rows must be sorted in time, without repeats")
    median = float(np.median(dt))
    gaps = np.flatnonzero(dt > max_gap * median)
    if gaps.size:
        i = int(gaps[0])
        raise ReferenceInputError(
            f"{at}: lines {lines[i]}-{lines[i + 1]}: a gap of {dt[i]:g} s (t = {data[i, 0]:g} to "
            f"{data[i + 1, 0]:g}), more than max_gap = {max_gap:g} times the median step "
            f"{median:g} s")
    read_only(data, lines)
    return Recording(path, data, lines)


@register
@dataclass(frozen=True, config=STRICT, kw_only=True)
class CsvReference(ReferenceKind):
    """A recorded path from a CSV file, smoothed and differentiated (module docstring)."""

    kind: Literal["csv"] = "csv"
    file: str
    """The CSV file (``t, x, y[, theta]``); relative to the scenario file's folder."""
    smoothing: NonNegative = 0.002
    """Standard deviation of the recorded positions' noise, m (``0``: interpolate)."""
    degree: Literal[3, 5] = 5
    """Spline degree: 5 gives a continuous ``omega_r'``; 3 one that jumps at the knots."""
    max_gap: Annotated[float, Field(gt=1.0)] = 5.0
    """Largest step between rows, as a multiple of the median step."""
    heading_tolerance: Annotated[float, Field(gt=0.0, le=math.pi)] = 0.5
    """Largest difference between a ``theta`` column and the smoothed path's heading, rad."""
    min_speed: Positive = 0.01
    """The smoothed path's speed must stay above this, m/s (trim rows where the robot stands)."""
    name: ClassVar[str] = "csv"

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo):
        path = Path(self.file).expanduser()
        if not str(self.file).strip():
            raise ValueError("reference.file must name a CSV file, got ''")
        base = (info.context or {}).get("base_dir") if info is not None else None
        if not path.is_absolute():
            path = (Path(base) / path if base else path).absolute()
        object.__setattr__(self, "file", str(path))  # frozen record: resolved once, here
        self._fitted  # noqa: B018 (read and fit now: a bad file is refused at construction)
        return self

    @property
    def recording(self) -> Recording:
        """The file's checked rows (read-only)."""
        return self._fitted[0]

    @property
    def path(self) -> SplinePath:
        """The smoothed spline path."""
        return self._fitted[1]

    @cached_property
    def _fitted(self) -> tuple[Recording, SplinePath]:
        """The file's rows and their spline, fitted once per process for the same section and
        the same file contents (:data:`~etsmc.references.base.FITS_KEPT`; the file is read
        every time, its digest is part of the key), read-only."""
        raw = _read_bytes(Path(self.file))
        return _FITS((data_key(self), hashlib.sha256(raw).hexdigest()), (self, raw))

    @staticmethod
    def _fit(source: tuple[CsvReference, bytes]) -> tuple[Recording, SplinePath]:
        self, raw = source
        rec = parse_recording(Path(self.file), raw, self.max_gap)
        t = rec.data[:, 0] - rec.data[0, 0]
        xy = rec.data[:, 1:3]
        at = f"reference.file: {rec.path}"
        try:
            from scipy.interpolate import BSpline, make_splprep  # scipy on first use

            spl, _ = make_splprep([xy[:, 0], xy[:, 1]], u=t, k=self.degree,
                                  s=2.0 * len(t) * self.smoothing**2)
        except ValueError as exc:
            raise ReferenceInputError(f"{at}: the smoothing spline cannot be fitted "
                                      f"({str(exc).splitlines()[0]})") from None
        spline = BSpline(spl.t, spl.c, spl.k)  # values (N, 2): time first

        def where(tt: float) -> str:
            return f"near line {rec.lines[int(np.argmin(np.abs(t - tt)))]}"

        theta0 = float(rec.data[0, 3]) if rec.data.shape[1] == 4 else None
        path = SplinePath.fit(spline, float(t[-1]), False, "csv", self.min_speed, theta0, where,
                             at=at)
        if theta0 is not None:
            heading = path.sample(t)[:, 2]
            off = np.abs(np.angle(np.exp(1j * (rec.data[:, 3] - heading))))
            bad = np.flatnonzero(off > self.heading_tolerance)
            if bad.size:
                i = int(bad[0])
                raise ReferenceInputError(
                    f"{at}: line {rec.lines[i]}: theta = {rec.data[i, 3]:g} differs from the "
                    f"smoothed path's heading {heading[i]:.4g} by {off[i]:.3g} rad, more than "
                    f"heading_tolerance = {self.heading_tolerance:g} (the robot must drive "
                    "forwards along the path)")
        return rec, path.read_only()

    @property
    def end_time(self) -> float:
        """Duration of the recording, s."""
        return self.path.end

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 7)``, columns ``REF_COLUMNS``, from the smoothing spline."""
        return self.path.sample(t)

    def data_files(self) -> tuple[str, ...]:
        """The recording (``file``, absolute)."""
        return (self.file,)

    def check_horizon(self, duration: float) -> None:
        """Refuse a simulation longer than the recording."""
        if duration > self.end_time * (1.0 + 1e-12):
            raise horizon_error("csv", self.end_time, duration,
                                "shorten simulation.duration to the recording")




_FITS = by_data(CsvReference._fit, FITS_KEPT)
"""The fitted recordings by their section's data and their file's digest."""
