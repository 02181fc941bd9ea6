"""A waypoint course: a smooth spline through points, timed by the user or by a speed.

``points = [[x, y], ...]`` (m) with either ``times`` (s, one per point, starting at 0) or a
``speed`` (m/s): then the times make the spline's mean speed between consecutive waypoints equal
``speed`` (chord-length times, refined against the fitted spline's arc length until no segment's
changes by more than :data:`SPEED_TOL`). Inside a segment the speed still varies (by 11 % on
the shipped course, see ``docs/references.md``). The spline is scipy's
:func:`~scipy.interpolate.make_interp_spline` of ``degree`` 5 (default: ``omega_r'``
continuous) or 3, with natural end conditions (``bc_type``) for an open course and periodic ones
for a closed one (``closed = true``: the course returns to its first point, the last time in
``times`` is the lap time, and the course repeats for ever).

An open course ends at its last time: a simulation longer than that is refused
(:meth:`WaypointsReference.check_horizon`) rather than extrapolated or held still (holding would
make ``v_r`` jump to zero, which no sliding surface of the article can follow).
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import ClassVar, Literal

import numpy as np
from pydantic import model_validator
from pydantic.dataclasses import dataclass

from etsmc.params import STRICT, Positive
from etsmc.references.base import (
    ReferenceInputError,
    ReferenceKind,
    horizon_error,
    refuse_repeats,
)
from etsmc.references.spline import SplinePath

SPEED_PASSES = 30
"""Most refinements of the times of a ``speed`` course against the fitted spline's arc length."""
SPEED_TOL = 1e-9
"""The refinement stops when no segment's arc length changes by more than this fraction."""
_GAUSS = np.polynomial.legendre.leggauss(16)


@dataclass(frozen=True, config=STRICT, kw_only=True)
class WaypointsReference(ReferenceKind):
    """A spline through waypoints (module docstring)."""

    kind: Literal["waypoints"] = "waypoints"
    points: tuple[tuple[float, float], ...]
    """Waypoints ``[[x, y], ...]``, m: at least ``degree + 1`` for an open course, 3 for a closed
    one; no two consecutive ones equal (nor the last and the first of a closed course)."""
    times: tuple[float, ...] | None = None
    """Time at each waypoint, s: strictly increasing from 0, one per point (a closed course: one
    more, the time back at the first point). Give ``times`` or ``speed``, not both."""
    speed: Positive | None = None
    """Speed along the course, m/s (times from the arc length)."""
    closed: bool = False
    """Return to the first point and repeat (periodic spline)."""
    degree: Literal[3, 5] = 5
    """Spline degree: 5 gives a continuous ``omega_r'``; 3 an ``omega_r'`` that jumps at the
    waypoints."""
    bc_type: Literal["natural", "not-a-knot"] = "natural"
    """End conditions of an open course: ``"natural"`` makes the derivatives of orders
    ``(degree + 1) / 2`` to ``degree - 1`` vanish at both ends (the third and fourth for degree 5;
    the second for degree 3, so that ``omega_r = 0`` at the ends); ``"not-a-knot"`` is scipy's
    default. A closed course is always ``"periodic"``."""
    min_speed: Positive = 1e-3
    """The spline's speed must stay above this, m/s (the heading is undefined where it stops)."""
    name: ClassVar[str] = "waypoints"

    @model_validator(mode="after")
    def _check(self):
        n = len(self.points)
        need = 3 if self.closed else self.degree + 1
        if n < need:
            what = "a closed course" if self.closed else f"an open degree-{self.degree} spline"
            hint = "" if self.closed or self.degree == 3 else " (degree = 3 needs 4)"
            raise ValueError(f"reference.points has {n} point(s); {what} needs at least "
                             f"{need}{hint}")
        refuse_repeats(np.array(self.points, dtype=float), self.closed)
        if (self.times is None) == (self.speed is None):
            raise ValueError("reference: give either times (s, one per waypoint) or speed (m/s)"
                             ", not " + ("both" if self.times is not None else "neither"))
        if self.times is not None:
            m = n + 1 if self.closed else n
            if len(self.times) != m:
                raise ValueError(f"reference.times has {len(self.times)} value(s), needs {m} (one "
                                 "per point" + (" plus the lap time" if self.closed else "") + ")")
            if self.times[0] != 0.0:
                raise ValueError(f"reference.times.0 must be 0, got {self.times[0]:g}")
            for i in range(1, m):
                if not self.times[i] > self.times[i - 1]:
                    raise ValueError(f"reference.times.{i} = {self.times[i]:g} must exceed "
                                     f"reference.times.{i - 1} = {self.times[i - 1]:g} "
                                     "(strictly increasing)")
        self._fitted  # noqa: B018 (fit now: a bad course is refused at construction)
        return self

    @property
    def path(self) -> SplinePath:
        """The fitted spline path."""
        return self._fitted[1]

    @property
    def waypoint_times(self) -> np.ndarray:
        """The time at each waypoint (closed: and the lap time), s."""
        return self._fitted[0]

    @cached_property
    def _fitted(self) -> tuple[np.ndarray, SplinePath]:
        from scipy.interpolate import make_interp_spline  # scipy on first use

        pts = np.array(self.points, dtype=float)
        if self.closed:
            pts = np.vstack([pts, pts[:1]])
        bc = _end_conditions(self)
        if self.times is not None:
            t = np.array(self.times, dtype=float)
            spline = make_interp_spline(t, pts, k=self.degree, bc_type=bc)
        else:
            lengths = np.hypot(*np.diff(pts, axis=0).T)
            for _ in range(SPEED_PASSES):
                t = np.concatenate([[0.0], np.cumsum(lengths)]) / self.speed
                if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
                    raise ReferenceInputError(
                        f"reference.points: no degree-{self.degree} spline through these points "
                        "can be timed at a constant speed (the curve doubles back on itself or "
                        "a segment's arc length vanishes); give times = [...], more points, or "
                        "degree = 3")
                spline = make_interp_spline(t, pts, k=self.degree, bc_type=bc)
                arcs = _arc_lengths(spline, t)
                done = np.max(np.abs(arcs / lengths - 1.0)) < SPEED_TOL
                lengths = arcs
                if done:
                    break

        def where(tt: float) -> str:
            i = int(np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(self.points) - 1))
            j = (i + 1) % len(self.points)
            return f"between reference.points.{i} and reference.points.{j}"

        return t, SplinePath.fit(spline, float(t[-1]), self.closed, "waypoints",
                                 self.min_speed, where=where)

    @property
    def end_time(self) -> float:
        """Last time of the course, s (``inf`` for a closed one)."""
        return math.inf if self.closed else self.path.end

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 7)``, columns ``REF_COLUMNS``, from the spline's derivatives."""
        return self.path.sample(t)

    def check_horizon(self, duration: float) -> None:
        """Refuse a simulation longer than an open course."""
        if duration > self.end_time * (1.0 + 1e-12):
            hint = ("shorten simulation.duration, lower reference.speed, add waypoints or set "
                    "reference.closed = true") if self.speed is not None else \
                "shorten simulation.duration, stretch reference.times or add waypoints"
            raise horizon_error("waypoints", self.end_time, duration, hint)




def _end_conditions(ref: WaypointsReference):
    """``bc_type`` for :func:`~scipy.interpolate.make_interp_spline` (field docstring)."""
    if ref.closed:
        return "periodic"
    if ref.bc_type == "not-a-knot":
        return None
    zero = [0.0, 0.0]
    ends = [(nu, zero) for nu in range((ref.degree + 1) // 2, ref.degree)]
    return ends, ends


def _arc_lengths(spline, t: np.ndarray) -> np.ndarray:
    """Arc length of the spline between consecutive times ``t`` (16-point Gauss-Legendre per
    segment: exact to rounding for the smooth speed of a spline segment)."""
    x, w = _GAUSS
    half = np.diff(t) / 2.0
    nodes = (t[:-1] + half)[:, None] + half[:, None] * x[None]
    d1 = spline(nodes.ravel(), 1).reshape(*nodes.shape, 2)
    return half * np.sum(w[None] * np.hypot(d1[..., 0], d1[..., 1]), axis=1)


__all__ = ["WaypointsReference"]
