"""A fitted spline path ``p(t) = (x_r(t), y_r(t))`` and the unicycle reference it defines.

Shared by the waypoint course and the recorded path. The columns come from the spline's own
derivatives (``p'``, ``p''``, ``p'''``; scipy's :class:`~scipy.interpolate.BSpline`) through
:func:`etsmc.references.base.planar_kinematics`, so they are exact for the spline; the heading is
``atan2(y', x')`` put on the branch of a dense unwrapped table (module :mod:`.base`). A quintic
spline has a continuous ``p'''``, hence a continuous ``omega_r'`` (the ``P`` term of (3.3)); a
cubic one gives an ``omega_r'`` that jumps at the knots.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.interpolate import BSpline

from etsmc.references.base import (
    MAX_SPEED,
    ReferenceInputError,
    check_grid,
    heading_on_branch,
    heading_table,
    kinematics,
    planar_kinematics,
    read_only,
)

TABLE_PER_INTERVAL = 32
"""Samples per knot interval of the heading table (at least :data:`TABLE_MIN`)."""
TABLE_MIN = 4001


@dataclass(frozen=True)
class SplinePath:
    """A spline path on ``[0, end]`` (repeated with period ``end`` when ``periodic``)."""

    spline: BSpline
    """``p(t)``: values of shape ``(N, 2)``."""
    end: float
    """Last time of the path (one lap when periodic), s."""
    periodic: bool
    table_t: np.ndarray
    table_theta: np.ndarray
    """Continuous heading on the dense grid ``table_t`` (rad)."""
    turn: float
    """Heading gained over one lap (a multiple of ``2 pi``; zero unless periodic), rad."""
    kind: str

    @classmethod
    def fit(cls, spline: BSpline, end: float, periodic: bool, kind: str, min_speed: float,
            theta0: float | None = None, where=None, at: str = "reference") -> SplinePath:
        """Build the heading table and refuse a path whose speed falls below ``min_speed``
        (m/s; the heading, hence ``omega_r``, is undefined where the path stops).
        ``where(t)`` names a time in the input (a row, a waypoint) and ``at`` the key (and file)
        for the error message."""
        intervals = max(1, len(np.unique(spline.t)) - 1)
        t = np.linspace(0.0, end, max(TABLE_MIN, TABLE_PER_INTERVAL * intervals + 1))
        d1 = spline(t, 1)
        speed = np.hypot(d1[:, 0], d1[:, 1])
        i = int(np.argmin(speed))
        if not speed[i] >= min_speed:
            near = f" ({where(float(t[i]))})" if where else ""
            raise ReferenceInputError(
                f"{at}: the {kind} spline's speed falls to {speed[i]:.3g} m/s at t = "
                f"{t[i]:.4g} s{near}, below min_speed = {min_speed:.3g} m/s (the path stops or "
                "turns back on itself there, and its heading is undefined)")
        j = int(np.argmax(speed))
        if speed[j] > MAX_SPEED:
            near = f" ({where(float(t[j]))})" if where else ""
            raise ReferenceInputError(
                f"{at}: the {kind} spline's speed reaches {speed[j]:.3g} m/s at t = {t[j]:.4g} s"
                f"{near}, more than the {MAX_SPEED:g} m/s a reference may")
        table = heading_table(t, d1, theta0)
        turn = 0.0
        if periodic:
            turn = 2.0 * math.pi * round((table[-1] - table[0]) / (2.0 * math.pi))
        return cls(spline, float(end), periodic, t, table, turn, kind)

    def read_only(self) -> SplinePath:
        """This path, its arrays (knots, coefficients, heading table) made read-only: a path
        kept by its data (:data:`etsmc.references.base.FITS_KEPT`) is shared by every record
        that has the same data."""
        read_only(self.spline.t, self.spline.c, self.table_t, self.table_theta)
        return self

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 7)``, columns ``REF_COLUMNS``: the pose and rates of the spline."""
        t = np.asarray(t, dtype=float)
        if t.shape == (1,):
            return np.array([self.row(float(t[0]))])
        if self.periodic:
            lap = np.floor(t / self.end)
            tm = np.clip(t - lap * self.end, 0.0, self.end)
        else:
            check_grid(self.kind, self.end, t)
            lap = np.zeros_like(t)
            tm = np.clip(t, 0.0, self.end)
        p, d1, d2, d3 = (self.spline(tm, nu) for nu in range(4))
        out = np.empty((len(t), 7))
        out[:, :2] = p
        raw = np.arctan2(d1[:, 1], d1[:, 0])
        out[:, 2] = heading_on_branch(raw, np.interp(tm, self.table_t, self.table_theta)) \
            + lap * self.turn
        out[:, 3:] = planar_kinematics(d1, d2, d3)
        return out

    def row(self, t: float) -> tuple[float, ...]:
        """The 7 columns at one time ``t`` (s) in plain floats, for the online tracker's one
        time a step: the spline's polynomial on the knot interval of ``t`` (scipy's
        :class:`~scipy.interpolate.PPoly` of each coordinate) by Horner's scheme with its first
        three derivatives; :meth:`sample`'s numbers to rounding."""
        end = self.end
        if self.periodic:
            lap = math.floor(t / end)
            tm = t - lap * end
        else:
            if not 0.0 <= t <= end * (1.0 + 1e-12) + 1e-12:
                check_grid(self.kind, end, np.array([t]))  # raises, naming the span
            lap, tm = 0, t
        tm = 0.0 if tm < 0.0 else end if tm > end else tm
        breaks, coef = self._pieces
        i = bisect.bisect_right(breaks, tm) - 1
        i = 0 if i < 0 else len(coef) - 1 if i >= len(coef) else i
        d = tm - breaks[i]
        x0 = x1 = x2 = x3 = y0 = y1 = y2 = y3 = 0.0
        for ax, ay in coef[i]:  # Horner's scheme for the value and three derivatives
            x3, x2, x1, x0 = x3 * d + x2, x2 * d + x1, x1 * d + x0, x0 * d + ax
            y3, y2, y1, y0 = y3 * d + y2, y2 * d + y1, y1 * d + y0, y0 * d + ay
        raw = math.atan2(y1, x1)
        tt, th = self._table
        j = bisect.bisect_right(tt, tm) - 1
        j = 0 if j < 0 else len(tt) - 2 if j > len(tt) - 2 else j
        near = th[j] + (th[j + 1] - th[j]) * (tm - tt[j]) / (tt[j + 1] - tt[j])
        theta = raw + 2.0 * math.pi * round((near - raw) / (2.0 * math.pi)) + lap * self.turn
        return (x0, y0, theta, *kinematics(x1, y1, 2.0 * x2, 2.0 * y2, 6.0 * x3, 6.0 * y3))

    @cached_property
    def _table(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return tuple(self.table_t.tolist()), tuple(self.table_theta.tolist())

    @cached_property
    def _pieces(self) -> tuple[tuple[float, ...], tuple[tuple[tuple[float, float], ...], ...]]:
        """Breakpoints and, per knot interval, the power-basis coefficients (highest first) of
        ``x_r`` and ``y_r``, paired."""
        from scipy.interpolate import BSpline, PPoly

        sp = self.spline
        px, py = (PPoly.from_spline(BSpline(sp.t, sp.c[:, j], sp.k)) for j in (0, 1))
        return tuple(px.x.tolist()), tuple(tuple(zip(cx, cy, strict=True)) for cx, cy
                                           in zip(px.c.T.tolist(), py.c.T.tolist(), strict=True))
