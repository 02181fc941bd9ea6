"""A waypoint course: a smooth spline through points, timed by the user or by a speed.

``points = [[x, y], ...]`` (m) with either ``times`` (s, one per point, starting at 0) or a
``speed`` (m/s): then the times make the spline's mean speed between consecutive waypoints equal
``speed`` (chord-length times, refined against the fitted spline's arc length until no segment's
changes by more than :data:`SPEED_TOL`), which fixes the curve, and the curve is then driven along
its arc length (:func:`_by_arc_length`), so that its speed is ``speed`` everywhere, not only on
average (before, it varied by 11 % on the shipped course). A spline overshoots its points; a
:class:`~etsmc.references.base.ReferenceWarning` says so when it leaves their convex hull by
more than ``hull_tolerance`` (``kind = "polyline"`` follows the straight segments). The spline is
scipy's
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
import warnings
from functools import cached_property
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic.dataclasses import dataclass

from etsmc._memo import by_data
from etsmc.components import register
from etsmc.params import STRICT, Positive
from etsmc.references.base import (
    FITS_KEPT,
    Coordinate,
    CourseKind,
    ReferenceInputError,
    ReferenceWarning,
    Speed,
    data_key,
    read_only,
    refuse_repeats,
)
from etsmc.references.spline import SplinePath

SPEED_PASSES = 30
"""Most refinements of the times of a ``speed`` course against the fitted spline's arc length."""
SPEED_TOL = 1e-9
"""The refinement stops when no segment's arc length changes by more than this fraction."""
MAX_DETOUR = 3.0
"""A ``speed`` course is refused when a segment's arc grows past this many times its chord while
its times are refined (the refinement diverges: the spline swings away)."""
ARC_SAMPLES = 64
"""Points per segment of the arc-length reparametrised spline of a ``speed`` course."""
NEWTON_PASSES = 20
"""Most Newton steps inverting the arc length."""
_GAUSS = np.polynomial.legendre.leggauss(16)


@register
@dataclass(frozen=True, config=STRICT, kw_only=True)
class WaypointsReference(CourseKind):
    """A spline through waypoints (module docstring)."""

    kind: Literal["waypoints"] = "waypoints"
    points: tuple[tuple[Coordinate, Coordinate], ...]
    """Waypoints ``[[x, y], ...]``, m: at least ``degree + 1`` for an open course, 3 for a closed
    one; no two consecutive ones equal (nor the last and the first of a closed course)."""
    times: tuple[float, ...] | None = None
    """Time at each waypoint, s: strictly increasing from 0, one per point (a closed course: one
    more, the time back at the first point). Give ``times`` or ``speed``, not both."""
    speed: Speed | None = None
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
    hull_tolerance: Annotated[float, Field(gt=0.0)] = 0.05
    """A warning when the spline leaves the convex hull of its points by more than this
    fraction of the points' largest distance apart (a spline overshoots what was drawn)."""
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
        """The time at each waypoint (closed: and the lap time), s; read-only."""
        return self._fitted[0]

    @cached_property
    def _fitted(self) -> tuple[np.ndarray, SplinePath]:
        """The waypoint times and the path, fitted once per process for the same data
        (:data:`~etsmc.references.base.FITS_KEPT`), read-only."""
        return _FITS(data_key(self), self)

    def _fit(self) -> tuple[np.ndarray, SplinePath]:
        pts = np.array(self.points, dtype=float)
        if self.closed:
            pts = np.vstack([pts, pts[:1]])
        bc = _end_conditions(self)
        if self.times is not None:
            t = np.array(self.times, dtype=float)
            spline = self._interpolate(t, pts, bc)
        else:
            chords = lengths = np.hypot(*np.diff(pts, axis=0).T)
            for _ in range(SPEED_PASSES):
                t = np.concatenate([[0.0], np.cumsum(lengths)]) / self.speed
                if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
                    raise ReferenceInputError(
                        f"reference.points: no degree-{self.degree} spline through these points "
                        "can be timed at a constant speed (the curve doubles back on itself or "
                        "a segment's arc length vanishes); give times = [...], more points, or "
                        "degree = 3")
                spline = self._interpolate(t, pts, bc)
                arcs = _arc_lengths(spline, t)
                done = np.max(np.abs(arcs / lengths - 1.0)) < SPEED_TOL
                lengths = arcs
                if done:
                    break
                i = int(np.argmax(arcs / chords))
                if arcs[i] > MAX_DETOUR * chords[i]:
                    j = (i + 1) % len(self.points)
                    raise ReferenceInputError(
                        f"reference.points: the degree-{self.degree} spline through these points "
                        f"swings away between reference.points.{i} and reference.points.{j} "
                        f"(an arc of {arcs[i]:.3g} m over a {chords[i]:.3g} m chord) when timed "
                        f"at speed = {self.speed:g} m/s; try degree = {8 - self.degree}, more "
                        "points on that stretch, times = [...], or kind = \"polyline\"")

        def where(tt: float) -> str:
            i = int(np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(self.points) - 1))
            j = (i + 1) % len(self.points)
            return f"between reference.points.{i} and reference.points.{j}"

        path = SplinePath.fit(spline, float(t[-1]), self.closed, "waypoints", self.min_speed,
                              where=where)
        if self.speed is not None:  # the same curve, driven at the asked speed
            path = SplinePath.fit(_by_arc_length(spline, t, self.speed, self.closed),
                                  float(t[-1]), self.closed, "waypoints", self.min_speed,
                                  where=where)
        _warn_outside_hull(self, path, where)
        read_only(t)
        return t, path.read_only()

    def _interpolate(self, t: np.ndarray, pts: np.ndarray, bc):
        """scipy's interpolating spline through ``pts`` at ``t``; its failure (a singular
        collocation matrix) said in terms of the course."""
        from scipy.interpolate import make_interp_spline  # scipy on first use

        try:
            return make_interp_spline(t, pts, k=self.degree, bc_type=bc)
        except (ValueError, np.linalg.LinAlgError) as exc:
            shape = "closed" if self.closed else "open"
            times = ", ".join(f"{x:.4g}" for x in t)
            how = "the given times" if self.times is not None else \
                f"times from the arc length at speed = {self.speed:g} m/s"
            raise ReferenceInputError(
                f"reference.points: no {shape} degree-{self.degree} spline passes through these "
                f"{len(self.points)} points at {how}, t = [{times}] s (scipy: "
                f"{str(exc).splitlines()[0]}); try degree = {8 - self.degree}, more evenly "
                "spaced points or times, more points, or kind = \"polyline\"") from None

    def horizon_hint(self) -> str:
        """What to change when a run is longer than the course."""
        return ("shorten simulation.duration, lower reference.speed, add waypoints or set "
                "reference.closed = true") if self.speed is not None else \
            "shorten simulation.duration, stretch reference.times or add waypoints"


_FITS = by_data(WaypointsReference._fit, FITS_KEPT)
"""The fitted courses by their section's data (its hull warning said again on every use)."""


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
    return _arcs(spline, t[:-1], t[1:])


def _arcs(spline, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Arc length of the spline from each ``a`` to each ``b`` (16-point Gauss-Legendre; ``a``
    and ``b`` in one knot interval, or the spline's smooth speed over a few)."""
    x, w = _GAUSS
    half = (b - a) / 2.0
    nodes = (a + half)[:, None] + half[:, None] * x[None]
    d1 = spline(nodes.ravel(), 1).reshape(*nodes.shape, 2)
    return half * np.sum(w[None] * np.hypot(d1[..., 0], d1[..., 1]), axis=1)


def _by_arc_length(spline, t: np.ndarray, speed: float, periodic: bool):
    """The curve of ``spline`` (waypoint times ``t``) driven at ``speed``: ``P(u(s))``, ``u(s)``
    the inverse of its arc length (Newton's method on :func:`_arcs`), interpolated by a spline of
    the same degree through :data:`ARC_SAMPLES` points per segment, evenly spaced in arc length.
    Each segment keeps its times (its arc length is ``speed`` times its duration already, to
    :data:`SPEED_TOL`), so the waypoints are passed at their times; the ends of an open course
    keep the curve's direction and curvature (``p' = speed T``, ``p'' = speed^2 kappa N``)."""
    from scipy.interpolate import make_interp_spline

    arcs = _arc_lengths(spline, t)
    frac = np.linspace(0.0, 1.0, ARC_SAMPLES + 1)[:-1]
    i = np.append(np.repeat(np.arange(len(t) - 1), ARC_SAMPLES), len(t) - 2)
    f = np.append(np.tile(frac, len(t) - 1), 1.0)
    s = f * arcs[i]  # arc length into segment i
    u = t[i] + f * (t[i + 1] - t[i])
    for _ in range(NEWTON_PASSES):
        miss = _arcs(spline, t[i], u) - s
        d1 = spline(u, 1)
        u = u - miss / np.hypot(d1[:, 0], d1[:, 1])
        if np.max(np.abs(miss)) < 1e-13 * float(np.sum(arcs)):
            break
    u[::ARC_SAMPLES] = t  # the waypoints themselves, exactly
    pts = spline(u)
    k = spline.k
    if periodic:
        pts[-1] = pts[0]
        bc = "periodic"
    else:
        ends = []
        for x in (t[0], t[-1]):
            d1, d2 = spline(x, 1), spline(x, 2)
            v2 = float(d1 @ d1)
            tangent = d1 / math.sqrt(v2)
            normal_part = (d2 - (d1 @ d2) / v2 * d1) / v2  # kappa N
            ends.append([(1, speed * tangent), (2, speed**2 * normal_part)][:(k - 1) // 2])
        bc = tuple(ends)
    return make_interp_spline(t[i] + f * (t[i + 1] - t[i]), pts, k=k, bc_type=bc)


def _warn_outside_hull(ref: WaypointsReference, path: SplinePath, where) -> None:
    """Warn (:class:`ReferenceWarning`) when the spline leaves the convex hull of its points by
    more than ``hull_tolerance`` times their largest distance apart."""
    pts = np.array(ref.points, dtype=float)
    size = float(np.max(np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))))
    t = path.table_t
    xy = path.spline(t)
    out = _outside(pts, xy)
    i = int(np.argmax(out))
    if out[i] > ref.hull_tolerance * size:
        warnings.warn(
            f"reference.points: the waypoints spline leaves the convex hull of its points by "
            f"{out[i]:.3g} m ({100 * out[i] / size:.3g} % of their {size:.3g} m extent, more "
            f"than hull_tolerance = {ref.hull_tolerance:g}) near t = {t[i]:.4g} s "
            f"({where(float(t[i]))}); kind = \"polyline\" follows the straight segments between "
            "the points", ReferenceWarning, stacklevel=2)


def _outside(pts: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Distance of each row of ``xy`` outside the convex hull of ``pts`` (0 inside), m."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = pts[ConvexHull(pts).vertices]
    except (QhullError, ValueError):  # collinear points: the hull is their segment
        d = pts - pts[0]
        axis = d[np.argmax(np.hypot(d[:, 0], d[:, 1]))]
        proj = d @ axis / (axis @ axis)
        hull = pts[[int(np.argmin(proj)), int(np.argmax(proj))]]
    a, b = hull, np.roll(hull, -1, axis=0)
    ab = b - a
    w = np.clip(np.einsum("mij,ij->mi", xy[:, None] - a[None], ab)
                / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    near = a[None] + w[..., None] * ab[None]
    dist = np.min(np.hypot(*(xy[:, None] - near).transpose(2, 0, 1)), axis=1)
    if len(hull) < 3:
        return dist
    cross = ab[None, :, 0] * (xy[:, None, 1] - a[None, :, 1]) \
        - ab[None, :, 1] * (xy[:, None, 0] - a[None, :, 0])
    inside = np.all(cross >= 0.0, axis=1)  # qhull lists a 2-D hull counter-clockwise
    return np.where(inside, 0.0, dist)


__all__ = ["WaypointsReference"]
