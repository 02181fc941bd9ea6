"""What every reference kind shares: the planar kinematics of a smooth path, the continuous
heading, the robot-limit check and Assumption 1's a priori bounds.

A reference is a record with ``sample(t) -> (len(t), 7)`` (columns
:data:`etsmc.reference.REF_COLUMNS`), ``end_time`` (the last time it is defined, ``inf`` for
an unending one) and ``check_horizon(duration)``. Every kind obeys the unicycle model of Section 4,
``x_r' = v_r cos(theta_r)``, ``y_r' = v_r sin(theta_r)``, ``theta_r' = omega_r``, which is what
the error dynamics (2.3) assume.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field

MAX_SPEED = 100.0
"""Fastest reference, m/s: no ground robot drives faster, and a mistyped ``1e300`` would make the
run "diverge" at its first step instead of being refused."""
MAX_TURN_RATE = 100.0
"""Fastest turn of a reference, rad/s (16 turns a second)."""
MAX_EXTENT = 1e6
"""Largest coordinate or size of a reference, m (1000 km)."""
MAX_ANGLE = 1e3
"""Largest heading or angle a reference is given, rad (159 turns)."""
MAX_FREQUENCY = 1e3
"""Largest angular frequency of a reference's velocity signal, rad/s (about 160 Hz: beyond any
control rate the article's grid supports)."""

Coordinate = Annotated[float, Field(ge=-MAX_EXTENT, le=MAX_EXTENT)]
"""A position coordinate, m (within :data:`MAX_EXTENT`)."""
Extent = Annotated[float, Field(gt=0.0, le=MAX_EXTENT)]
"""A positive size, m (at most :data:`MAX_EXTENT`)."""
Speed = Annotated[float, Field(gt=0.0, le=MAX_SPEED)]
"""A positive speed, m/s (at most :data:`MAX_SPEED`)."""
Angle = Annotated[float, Field(ge=-MAX_ANGLE, le=MAX_ANGLE)]
"""An angle, rad (within :data:`MAX_ANGLE`)."""

LIMIT_GRID = 20_001
"""Samples of ``[0, duration]`` on which :func:`check_limits` looks for ``v_max``, ``omega_max``."""


REPEAT_TOL = 1e-9
"""Two consecutive points of a course closer than this (m) are a repeated point."""
FITS_KEPT = 16
"""Fitted paths of each kind kept per process, keyed by their section's data
(:func:`etsmc._memo.by_data`): a benchmark, a Monte Carlo batch or a tuning study builds the same
reference section for every entry, run or trial, and fits it once. A recorded path of
:data:`~etsmc.references.recorded.MAX_ROWS` rows interpolated (``smoothing = 0``) keeps 2.8 MB of
arrays (measured: a 159,841-sample heading table), smoothed at 2 mm 0.2 MB."""


class ReferenceInputError(ValueError):
    """A reference that cannot be used; the message is one line naming the key, file or row."""


class ReferenceWarning(UserWarning):
    """A reference that runs but is likely not what was meant (one line naming the key)."""


def data_key(record) -> str:
    """The validated data of a reference record (its fields, every float exact: ``-0.0``,
    ``inf`` are told apart) as JSON text: what its fitted path depends on, the key under which it
    is kept (:data:`FITS_KEPT`)."""
    return json.dumps(dataclasses.asdict(record))


def read_only(*arrays: np.ndarray) -> None:
    """Make ``arrays`` read-only in place: a fitted path is shared by every record of the same
    data, so no caller may write into it."""
    for a in arrays:
        a.flags.writeable = False


def refuse_repeats(points: np.ndarray, closed: bool) -> None:
    """Refuse a course (``reference.points``, shape ``(n, 2)``) with two consecutive equal
    points, or a closed one whose last point repeats its first: a ``ValueError`` naming them."""
    gaps = np.hypot(*np.diff(points, axis=0).T)
    for i in np.flatnonzero(gaps < REPEAT_TOL):
        raise ValueError(f"reference.points.{i + 1} = [{points[i + 1, 0]:g}, "
                         f"{points[i + 1, 1]:g}] repeats reference.points.{i}; remove one of "
                         "them")
    if closed and math.dist(points[0], points[-1]) < REPEAT_TOL:
        raise ValueError(f"reference.points.{len(points) - 1} repeats reference.points.0: a "
                         "closed course returns to its first point by itself; drop the last point")


def planar_kinematics(d1: np.ndarray, d2: np.ndarray, d3: np.ndarray) -> np.ndarray:
    """``v_r``, ``omega_r``, ``v_r'``, ``omega_r'`` of a planar path from its derivatives.

    Parameters
    ----------
    d1, d2, d3
        ``p'``, ``p''``, ``p'''`` of the position ``p(t) = (x_r, y_r)``, shape ``(N, 2)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 4)``: the columns of :func:`kinematics`.
    """
    return np.column_stack(kinematics(d1[:, 0], d1[:, 1], d2[:, 0], d2[:, 1], d3[:, 0],
                                      d3[:, 1]))


def kinematics(x1, y1, x2, y2, x3, y3):
    """``(v_r, omega_r, v_r', omega_r')`` from the derivatives of ``x_r``, ``y_r`` (floats, or
    arrays of one shape): ``v_r = |p'|``, ``omega_r = (x' y'' - y' x'') / v_r^2`` (the heading
    ``atan2(y', x')`` differentiated, so that Section 4's unicycle model holds exactly),
    ``v_r' = (x' x'' + y' y'') / v_r`` and
    ``omega_r' = (x' y''' - y' x''') / v_r^2 - 2 omega_r v_r' / v_r``."""
    v2 = x1 * x1 + y1 * y1
    v = v2**0.5
    dot = x1 * x2 + y1 * y2
    omega = (x1 * y2 - y1 * x2) / v2
    return v, omega, dot / v, (x1 * y3 - y1 * x3) / v2 - 2.0 * omega * dot / v2


def heading_table(t: np.ndarray, d1: np.ndarray, theta0: float | None = None) -> np.ndarray:
    """The continuous (unwrapped) heading ``atan2(y', x')`` on a dense sorted grid ``t``.

    ``theta0`` picks the branch at ``t[0]`` (the ``2 pi`` multiple of ``atan2`` nearest to it);
    without it the branch at ``t[0]`` is ``(-pi, pi]``. The grid must be dense enough that the
    heading turns by less than ``pi`` between samples (checked).
    """
    raw = np.arctan2(d1[:, 1], d1[:, 0])
    table = np.unwrap(raw)
    if theta0 is not None:
        table += 2.0 * math.pi * round((theta0 - table[0]) / (2.0 * math.pi))
    jump = float(np.max(np.abs(np.diff(table)))) if len(t) > 1 else 0.0
    if jump > 1.0:  # pragma: no cover - callers refine the grid or refuse the path first
        raise ReferenceInputError(f"reference: the heading turns by {jump:.3g} rad between two "
                                  f"samples near t = {t[int(np.argmax(np.abs(np.diff(table))))]:.4g} s")
    return table


def heading_on_branch(raw: np.ndarray, near: np.ndarray) -> np.ndarray:
    """``raw`` (``atan2`` values) moved by the multiple of ``2 pi`` that brings each nearest to
    ``near`` (the interpolated continuous heading, accurate to much less than ``pi``)."""
    return raw + 2.0 * math.pi * np.round((near - raw) / (2.0 * math.pi))


def check_limits(reference, duration: float, v_max: float | None = None,
                 omega_max: float | None = None, n: int = LIMIT_GRID) -> None:
    """Refuse a reference that asks more of the robot than it can give.

    Samples ``reference`` on ``n`` points of ``[0, duration]`` and raises
    :class:`ReferenceInputError` naming the first time at which ``|v_r| > v_max`` or
    ``|omega_r| > omega_max`` (m/s, rad/s; ``None``: no limit). The reference must cover
    ``[0, duration]`` (:meth:`check_horizon` first).
    """
    reference.check_horizon(duration)
    t = np.linspace(0.0, duration, max(2, int(n)))
    s = reference.sample(t)
    for col, limit, name, unit in ((3, v_max, "v", "m/s"), (4, omega_max, "omega", "rad/s")):
        if limit is None:
            continue
        over = np.flatnonzero(np.abs(s[:, col]) > limit)
        if over.size:
            i = int(over[0])
            peak = int(np.argmax(np.abs(s[:, col])))
            raise ReferenceInputError(
                f"reference: |{name}_r| = {abs(s[i, col]):.4g} {unit} at t = {t[i]:.4g} s exceeds "
                f"the robot's {name}_max = {limit:.4g} {unit} (peak {abs(s[peak, col]):.4g} {unit} "
                f"at t = {t[peak]:.4g} s); slow the reference down or raise the limit")


@dataclass(frozen=True)
class ReferenceBounds:
    """Assumption 1's constants for a reference over ``[0, T]`` (Section 3, Assumption 1)."""

    v_m: float
    """``sup |v_r|``, m/s."""
    omega_m: float
    """``sup |omega_r|``, rad/s."""
    g: float
    """``inf |omega_r|``, rad/s (Assumption 1 needs ``g > 0``)."""
    t_g: float
    """Where ``|omega_r|`` is smallest, s."""
    omega_dot_m: float
    """``sup |omega_r'|``, rad/s^2."""


def sampled_bounds(reference, duration: float, n: int) -> ReferenceBounds:
    """Assumption 1's bounds of any reference from ``n`` samples of ``[0, duration]``, each widened
    by the largest sampled rate times ``h / 2`` (``h`` the grid step; for ``omega_r'`` the rate is
    the largest sampled difference quotient): bounds to first order in ``h``, not samples."""
    reference.check_horizon(duration)
    t = np.linspace(0.0, duration, n)
    h = duration / (n - 1)
    s = reference.sample(t)
    v, w, vd, wd = s[:, 3], s[:, 4], s[:, 5], s[:, 6]
    wdd_bar = float(np.max(np.abs(np.diff(wd)))) / h if n > 1 else 0.0
    return widened_bounds(t, h, v, w, wd, float(np.max(np.abs(vd))), float(np.max(np.abs(wd))),
                          wdd_bar)


def widened_bounds(t: np.ndarray, h: float, v: np.ndarray, w: np.ndarray, wd: np.ndarray,
                   vd_bar: float, wd_bar: float, wdd_bar: float) -> ReferenceBounds:
    """Assumption 1's bounds from samples of ``v_r``, ``omega_r``, ``omega_r'`` on the uniform
    grid ``t`` of step ``h``, each widened by a bound of its rate (``vd_bar``, ``wd_bar``,
    ``wdd_bar``) times ``h / 2``, so that they hold between the samples too."""
    i_g = int(np.argmin(np.abs(w)))
    return ReferenceBounds(
        v_m=float(np.max(np.abs(v))) + vd_bar * h / 2.0,
        omega_m=float(np.max(np.abs(w))) + wd_bar * h / 2.0,
        g=max(0.0, float(np.abs(w[i_g])) - wd_bar * h / 2.0),
        t_g=float(t[i_g]),
        omega_dot_m=float(np.max(np.abs(wd))) + wdd_bar * h / 2.0)


class ReferenceKind:
    """What every reference kind shares: the robot-limit check and Assumption 1's bounds from
    samples; a kind overrides :meth:`check_horizon` when its path ends, and :meth:`bounds` when
    it knows them exactly."""

    role: ClassVar[str] = "reference"
    """Its role in the component registry (:mod:`etsmc.components`)."""

    def check_horizon(self, duration: float) -> None:
        """An unending (or periodic) reference: any duration."""

    def check_limits(self, duration: float, v_max: float | None = None,
                     omega_max: float | None = None) -> None:
        """Refuse a reference beyond the robot's limits (:func:`check_limits`)."""
        check_limits(self, duration, v_max, omega_max)

    def bounds(self, duration: float, n: int) -> ReferenceBounds:
        """Assumption 1's bounds from ``n`` samples (:func:`sampled_bounds`)."""
        return sampled_bounds(self, duration, n)

    def data_files(self) -> tuple[str, ...]:
        """The files the reference reads (absolute paths); none for a reference in closed form."""
        return ()


class CourseKind(ReferenceKind):
    """A course through points (``closed``, a ``path`` with ``end`` and ``sample``): an open one
    ends at its last point, a closed one repeats; a kind names itself in :attr:`name` and says
    how to make a run fit in :meth:`horizon_hint`."""

    @property
    def end_time(self) -> float:
        """Last time of the course, s (``inf`` for a closed one)."""
        return math.inf if self.closed else self.path.end

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 7)``, columns :data:`etsmc.reference.REF_COLUMNS`, from the path."""
        return self.path.sample(t)

    def check_horizon(self, duration: float) -> None:
        """Refuse a simulation longer than an open course."""
        if duration > self.end_time * (1.0 + 1e-12):
            raise horizon_error(self.name, self.end_time, duration, self.horizon_hint())

    def horizon_hint(self) -> str:
        """What to change when a run is longer than the course."""
        return "shorten simulation.duration, lower reference.speed or set reference.closed = true"


def horizon_error(kind: str, end: float, duration: float, hint: str) -> ReferenceInputError:
    """The one-line error for a simulation longer than a path that ends."""
    return ReferenceInputError(
        f"reference: the {kind} path ends at t = {end:.6g} s, before simulation.duration = "
        f"{duration:.6g} s; {hint}")


def check_grid(kind: str, end: float, t: np.ndarray) -> None:
    """Refuse sample times outside ``[0, end]`` (a path is not extrapolated)."""
    if len(t) and (float(np.min(t)) < 0.0 or float(np.max(t)) > end * (1.0 + 1e-12) + 1e-12):
        raise ReferenceInputError(
            f"reference: the {kind} path is defined on [0, {end:.6g}] s, asked for t in "
            f"[{float(np.min(t)):.6g}, {float(np.max(t)):.6g}] s (a path is not extrapolated)")
