"""A polyline course: the straight segments between points, driven at one speed, each corner
rounded by a circular arc of a given radius, optionally entered and left along clothoids.

``points = [[x, y], ...]`` (m), ``speed`` (m/s), ``radius`` (m), ``transition`` (m) and
``closed``. The path is parametrised by its arc length, ``s = speed t``: ``v_r = speed``,
``v_r' = 0``, ``omega_r = speed kappa(s)`` and ``omega_r' = speed^2 kappa'(s)``, with the
curvature ``kappa`` of the piece at ``s``:

- a straight piece: ``kappa = 0``;
- a corner of turn ``Delta`` (rad, the change of direction at the point) without transition: an arc
  of radius ``radius`` tangent to both segments, which starts ``radius tan(|Delta| / 2)`` before
  the point; ``kappa`` jumps from 0 to ``1 / radius`` and back, so ``omega_r`` jumps and
  ``omega_r'`` is unbounded there (a step's derivative);
- with ``transition = L > 0``: a clothoid (Euler spiral, ``kappa`` linear in ``s``) of length ``L``
  from ``kappa = 0`` to ``1 / radius``, the arc, and the mirror clothoid back to 0, so that
  ``omega_r`` is continuous and ``omega_r' = +-speed^2 / (radius L)`` on the clothoids (it still
  jumps where a clothoid meets a straight or the arc). Each clothoid turns by ``L / (2 radius)``,
  so ``L <= radius |Delta|``; the corner starts ``(radius + p) tan(|Delta| / 2) + k`` before
  the point, ``p``, ``k`` the clothoid's shift and lead (:func:`corner_reach`).

Poses come in closed form: a straight line, an arc (its chord), a clothoid by Fresnel integrals
(scipy's :func:`~scipy.special.fresnel`). An open course runs from the first point to the last and
ends there (a longer simulation is refused); a closed one starts where the corner at the first
point ends, heading for the second point, and repeats for ever, its heading gaining the sum of the
turns (``+-2 pi`` for a simple polygon) each lap.

Assumption 1 (``|omega_r| >= g > 0``) fails on every straight piece and where a clothoid starts
(``omega_r = 0``): ``etsmc check`` reports ``assumption1.g``, and surface (3.1) does not steer
``E_y`` there, as for the ``line`` kind. Tracking a polyline is outside the article's theory.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic.dataclasses import dataclass as record

from etsmc._memo import by_data
from etsmc.components import register
from etsmc.params import STRICT
from etsmc.references.base import (
    FITS_KEPT,
    MAX_EXTENT,
    MAX_TURN_RATE,
    Coordinate,
    CourseKind,
    Extent,
    ReferenceBounds,
    ReferenceInputError,
    Speed,
    check_grid,
    data_key,
    read_only,
    refuse_repeats,
)

STRAIGHT, ARC, SPIRAL = 0, 1, 2
"""Kinds of piece."""
CORNER_TOL = 1e-9
"""A turn smaller than this (rad) is no corner (collinear points)."""
REVERSE_TOL = 1e-6
"""A turn within this of ``pi`` (rad) turns the path back on itself: refused."""
FIT_TOL = 1e-9
"""Slack (m) on a segment's length when two corners share it."""


def corner_reach(radius: float, transition: float, turn: float) -> float:
    """How far before (and after) its point a corner of turn ``turn`` (rad) starts, m.

    ``radius tan(|turn| / 2)`` for a circular corner; with clothoids of length ``L``, the classic
    symmetric spiral-arc-spiral tangent length ``(R + p) tan(|turn| / 2) + k``, where the
    clothoid's end lies at ``(x_c, y_c) = sqrt(pi R L) (C(z), S(z))``, ``z = sqrt(L / (pi R))``,
    ``p = y_c - R (1 - cos tau)`` and ``k = x_c - R sin tau``, ``tau = L / (2 R)``.
    """
    a = abs(turn)
    if a < CORNER_TOL:
        return 0.0
    if transition == 0.0:
        return radius * math.tan(a / 2.0)
    from scipy.special import fresnel

    scale = math.sqrt(math.pi * radius * transition)
    s, c = fresnel(math.sqrt(transition / (math.pi * radius)))
    tau = transition / (2.0 * radius)
    p = scale * float(s) - radius * (1.0 - math.cos(tau))
    k = scale * float(c) - radius * math.sin(tau)
    return (radius + p) * math.tan(a / 2.0) + k


def piece_constants(kind: int, x0: float, y0: float, th0: float, k0: float,
                    dk: float) -> tuple:
    """A piece as :func:`piece_pose` reads it: its start ``(kind, x0, y0, th0, k0, dk)`` and what
    depends on the piece alone (the heading's cosine and sine; for a clothoid, its square
    completed, below)."""
    if kind != SPIRAL:
        return kind, x0, y0, th0, k0, dk, math.cos(th0), math.sin(th0)
    from scipy.special import fresnel

    lead = k0 / dk  # u + lead: arc length from the spiral's inflection point
    root = math.sqrt(abs(dk) / math.pi)
    th_c = th0 - 0.5 * k0 * lead
    f_s, f_c = (float(v) for v in fresnel(lead * root))
    return (kind, x0, y0, th0, k0, dk, math.cos(th_c), math.sin(th_c), lead, root,
            1.0 if dk > 0.0 else -1.0, f_s, f_c)


def piece_pose(piece: tuple, u, xp=np):
    """Pose ``(x, y, theta)`` at arc length ``u`` (a float, with ``xp = math``, or an array) into
    a piece (:func:`piece_constants`) that starts at ``(x0, y0, th0)`` with curvature ``k0``
    changing at ``dk`` per metre: a line; an arc, by its chord ``2 sin(k0 u / 2) / k0`` (exact
    for small ``k0``); a clothoid, whose heading ``th0 + k0 u + dk u^2 / 2`` is completed to a
    square ``th_c + dk (u + lead)^2 / 2`` for the Fresnel integrals ``C``, ``S``."""
    kind, x0, y0, th0, k0, dk, cos0, sin0 = piece[:8]
    th = th0 + k0 * u + 0.5 * dk * u * u
    if kind == STRAIGHT:
        return x0 + u * cos0, y0 + u * sin0, th
    if kind == ARC:
        half = 0.5 * k0 * u
        sinc = np.sinc(half / math.pi) if xp is np else \
            (math.sin(half) / half if half != 0.0 else 1.0)
        chord = u * sinc
        return x0 + chord * xp.cos(th0 + half), y0 + chord * xp.sin(th0 + half), th
    from scipy.special import fresnel

    lead, root, sign, f_s, f_c = piece[8:]
    s1, c1 = fresnel((u + lead) * root)
    dc, ds = (c1 - f_c) / root, sign * (s1 - f_s) / root
    return x0 + cos0 * dc - sin0 * ds, y0 + sin0 * dc + cos0 * ds, th


@dataclass(frozen=True)
class PolylinePath:
    """The pieces of a polyline course, by arc length (module docstring)."""

    s0: np.ndarray
    """Arc length where each piece starts, m; shape ``(P,)``, from 0."""
    kinds: np.ndarray
    """:data:`STRAIGHT`, :data:`ARC` or :data:`SPIRAL` per piece."""
    start: np.ndarray
    """``x0, y0, theta0, kappa0, kappa'`` per piece; shape ``(P, 5)``."""
    length: float
    """Length of the course (one lap), m."""
    turn: float
    """Heading gained over one lap (closed), rad."""
    speed: float
    closed: bool

    @cached_property
    def _s0_list(self) -> tuple[float, ...]:
        return tuple(self.s0.tolist())

    @cached_property
    def _rows(self) -> tuple[tuple, ...]:
        return tuple(piece_constants(int(k), *row) for k, row in zip(self.kinds.tolist(),
                                                                     self.start.tolist(),
                                                                     strict=True))

    def read_only(self) -> PolylinePath:
        """This path, its arrays made read-only: a path kept by its data
        (:data:`etsmc.references.base.FITS_KEPT`) is shared by every record that has the same
        data."""
        read_only(self.s0, self.kinds, self.start)
        return self

    @property
    def end(self) -> float:
        """Time of one lap (the end of an open course), s."""
        return self.length / self.speed

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 7)``, columns ``REF_COLUMNS``."""
        t = np.asarray(t, dtype=float)
        if t.shape == (1,):
            return np.array([self.row(float(t[0]))])
        if not self.closed:
            check_grid("polyline", self.end, t)
        s = self.speed * t
        lap = np.floor(s / self.length) if self.closed else np.zeros_like(s)
        sm = np.clip(s - lap * self.length, 0.0, self.length)
        out = np.empty((len(t), 7))
        out[:, 3], out[:, 5] = self.speed, 0.0
        idx = np.searchsorted(self.s0, sm, side="right") - 1
        for i in np.unique(idx):
            sel = idx == i
            piece = self._rows[i]
            k0, dk = piece[4], piece[5]
            u = sm[sel] - self._s0_list[i]
            out[sel, 0], out[sel, 1], out[sel, 2] = piece_pose(piece, u)
            out[sel, 4] = self.speed * (k0 + dk * u)
            out[sel, 6] = self.speed**2 * dk
        out[:, 2] += lap * self.turn
        return out

    def row(self, t: float) -> tuple[float, ...]:
        """The 7 columns at one time ``t`` (s), plain floats: :meth:`sample`'s numbers without
        its array work, for the online tracker's one time a step."""
        s = self.speed * t
        if self.closed:
            lap = math.floor(s / self.length)
            s -= lap * self.length
        else:
            if not 0.0 <= t <= self.end * (1.0 + 1e-12) + 1e-12:
                check_grid("polyline", self.end, np.array([t]))  # raises, naming the span
            lap = 0
        s = min(max(s, 0.0), self.length)
        i = bisect.bisect_right(self._s0_list, s) - 1
        piece = self._rows[i]
        k0, dk = piece[4], piece[5]
        u = s - self._s0_list[i]
        x, y, th = piece_pose(piece, u, math)
        return (float(x), float(y), float(th) + lap * self.turn, self.speed,
                self.speed * (k0 + dk * u), 0.0, self.speed**2 * dk)


def build_path(points: np.ndarray, closed: bool, radius: float, transition: float,
               speed: float) -> PolylinePath:
    """The pieces of the course through ``points`` (shape ``(n, 2)``); raises
    :class:`ReferenceInputError` naming the corner (``reference.points.i``) that a radius or a
    transition does not fit, with the largest radius that fits every corner."""
    n = len(points)
    seg = np.roll(points, -1, axis=0) - points if closed else np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    m = len(seg)
    corners = range(n) if closed else range(1, n - 1)
    turn = np.zeros(n)
    for i in corners:
        turn[i] = math.remainder(heading[i % m] - heading[i - 1], 2.0 * math.pi)
        if abs(turn[i]) > math.pi - REVERSE_TOL:
            raise ReferenceInputError(f"reference.points.{i}: the course turns back on itself "
                                      "there (a turn of 180 degrees), which no corner can round")
        if abs(turn[i]) >= CORNER_TOL and transition > radius * abs(turn[i]):
            raise ReferenceInputError(
                f"reference.transition = {transition:g} m is too long for the corner at "
                f"reference.points.{i} (a turn of {abs(turn[i]):.4g} rad): its two clothoids "
                f"would turn by more than the corner; at radius = {radius:g} m the transition "
                f"can be at most {radius * abs(turn[i]):.4g} m")
    reach = np.array([corner_reach(radius, transition, turn[i]) for i in range(n)])
    _check_fit(points, closed, radius, transition, turn, reach, lengths)
    pieces: list[tuple[int, float, float, float, float, float, float]] = []
    th = float(heading[0])
    for j in range(m):  # segment j runs from point j to point j + 1; then the corner at j + 1
        a = points[j] + reach[j] * seg[j] / lengths[j]
        straight = lengths[j] - reach[j] - reach[(j + 1) % n]  # no reach at an open end
        if straight > 0.0:
            pieces.append((STRAIGHT, straight, a[0], a[1], th, 0.0, 0.0))
        k = (j + 1) % n
        if abs(turn[k]) < CORNER_TOL:
            th += float(turn[k])
            continue
        b = points[k] - reach[k] * seg[j] / lengths[j]
        g = 1.0 if turn[k] > 0.0 else -1.0
        parts = [(SPIRAL, transition, 0.0, g / (radius * transition))] if transition else []
        arc = radius * abs(turn[k]) - transition
        if arc > 0.0:
            parts.append((ARC, arc, g / radius, 0.0))
        if transition:
            parts.append((SPIRAL, transition, g / radius, -g / (radius * transition)))
        x, y, h = float(b[0]), float(b[1]), th
        for kind, length, k0, dk in parts:
            pieces.append((kind, length, x, y, h, k0, dk))
            x, y, h = (float(c) for c in piece_pose(piece_constants(kind, x, y, h, k0, dk),
                                                     length, math))
        th += float(turn[k])
    lengths_p = np.array([p[1] for p in pieces])
    return PolylinePath(
        s0=np.concatenate([[0.0], np.cumsum(lengths_p)[:-1]]),
        kinds=np.array([p[0] for p in pieces], dtype=np.int64),
        start=np.array([p[2:] for p in pieces]), length=float(np.sum(lengths_p)),
        turn=float(np.sum(turn)) if closed else 0.0, speed=speed, closed=closed)


def _check_fit(points, closed, radius, transition, turn, reach, lengths) -> None:
    """Refuse corners that need more of a segment than it has (two corners share a segment;
    an open course's first and last segments end at their points)."""
    from scipy.optimize import brentq

    n, m = len(points), len(lengths)
    worst = None
    for j in range(m):
        ends = [i for i in (j, (j + 1) % n) if (closed or 0 < i < n - 1)
                and abs(turn[i]) >= CORNER_TOL]
        need = sum(reach[i] for i in ends)
        if need <= lengths[j] + FIT_TOL:
            continue
        lo = max((transition / abs(turn[i]) for i in ends), default=0.0) * (1.0 + 1e-12)

        def fits(r, ends=ends, j=j):
            return sum(corner_reach(r, transition, turn[i]) for i in ends) - lengths[j]

        largest = brentq(fits, lo, radius, xtol=1e-12) if fits(lo) < 0.0 else 0.0
        if worst is None or largest < worst[0]:
            worst = (largest, j, ends, need)
    if worst is None:
        return
    largest, j, ends, need = worst
    k = (j + 1) % n
    names = " and ".join(f"reference.points.{i}" for i in ends)
    what = "the corners at" if len(ends) > 1 else "the corner at"
    fix = (f"the largest radius that fits every corner is {_floor(largest)} m" if largest > 0.0
           else f"no radius fits with transition = {transition:g} m; shorten it")
    raise ReferenceInputError(
        f"reference.radius = {radius:g} m does not fit {what} {names}: "
        f"{'they need' if len(ends) > 1 else 'it needs'} {need:.4g} m of the {lengths[j]:.4g} m "
        f"segment from reference.points.{j} to reference.points.{k}; {fix}")


def _floor(x: float) -> str:
    """``x`` rounded down to 4 significant digits (a radius quoted as fitting must fit)."""
    e = math.floor(math.log10(x)) - 3
    return f"{math.floor(x / 10.0**e) * 10.0**e:.4g}"


@register
@record(frozen=True, config=STRICT, kw_only=True)
class PolylineReference(CourseKind):
    """Straight segments through points at one speed, corners rounded (module docstring)."""

    kind: Literal["polyline"] = "polyline"
    points: tuple[tuple[Coordinate, Coordinate], ...]
    """Corner points ``[[x, y], ...]``, m: at least 2 for an open course, 3 for a closed one; no
    two consecutive ones equal (nor the last and the first of a closed course)."""
    speed: Speed
    """Speed along the course, m/s."""
    radius: Extent = 0.5
    """Radius of the arc that rounds each corner, m (it must fit: the tangent lengths of two
    corners cannot exceed the segment between them)."""
    transition: Annotated[float, Field(ge=0.0, le=MAX_EXTENT)] = 0.0
    """Length of the clothoid into and out of each corner, m (``0``: circular corners, where
    ``omega_r`` jumps; ``> 0``: ``omega_r`` continuous)."""
    closed: bool = False
    """Return to the first point and repeat."""
    name: ClassVar[str] = "polyline"

    @model_validator(mode="after")
    def _check(self):
        n, need = len(self.points), 3 if self.closed else 2
        if n < need:
            what = "a closed course" if self.closed else "an open course"
            raise ValueError(f"reference.points has {n} point(s); {what} needs at least {need}")
        refuse_repeats(np.array(self.points, dtype=float), self.closed)
        if self.speed / self.radius > MAX_TURN_RATE:
            raise ValueError(f"reference.radius = {self.radius:g} m at speed = {self.speed:g} "
                             f"m/s turns at {self.speed / self.radius:.4g} rad/s, more than the "
                             f"{MAX_TURN_RATE:g} rad/s a reference may; the radius must be at "
                             f"least {self.speed / MAX_TURN_RATE:.4g} m")
        self.path  # noqa: B018 (build now: a corner that does not fit is refused here)
        return self

    @cached_property
    def path(self) -> PolylinePath:
        """The course's pieces, built once per process for the same data
        (:data:`~etsmc.references.base.FITS_KEPT`), read-only."""
        return _PATHS(data_key(self), self)

    def _build(self) -> PolylinePath:
        return build_path(np.array(self.points, dtype=float), self.closed, self.radius,
                          self.transition, self.speed).read_only()

    def bounds(self, duration: float, n: int) -> ReferenceBounds:
        """Assumption 1's constants, exact: ``v_m = speed``, ``omega_m = speed / radius`` (if a
        corner is reached), ``g = 0`` where a straight or a clothoid's start is reached, and
        ``omega_dot_m`` = ``speed^2 / (radius transition)`` with clothoids, unbounded (``inf``)
        at a circular corner, where ``omega_r`` jumps."""
        self.check_horizon(duration)
        p = self.path
        s_end = self.speed * duration
        reached = p.s0 <= s_end if not p.closed or s_end < p.length else np.ones(len(p.s0), bool)
        kinds, k0 = p.kinds[reached], p.start[reached, 3]
        least = np.where(kinds == ARC, np.abs(k0), 0.0)
        i = int(np.argmin(least))
        arcs = kinds == ARC
        if np.any(kinds == SPIRAL):
            dot = self.speed**2 / (self.radius * self.transition)
        else:
            dot = math.inf if np.any(arcs) else 0.0
        return ReferenceBounds(
            v_m=self.speed, omega_m=self.speed / self.radius if np.any(kinds != STRAIGHT) else 0.0,
            g=self.speed * float(least[i]), t_g=float(p.s0[reached][i]) / self.speed,
            omega_dot_m=dot)


_PATHS = by_data(PolylineReference._build, FITS_KEPT)
"""The built courses by their section's data."""

__all__ = ["PolylineReference"]
