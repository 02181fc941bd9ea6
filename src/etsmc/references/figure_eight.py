"""An analytic figure-eight: the lemniscate of Gerono, in closed form.

``x = c_x + a sin(w t)``, ``y = c_y + b sin(2 w t)`` with ``w = 2 pi / period``, turned by
``rotation`` about the centre. With ``b = a / 2`` this is Gerono's lemniscate ``x = a sin(w t)``,
``y = a sin(w t) cos(w t)`` (the defaults, ``a = 2`` m, ``b = 1`` m); other ``b`` stretch it
vertically (a 1:2 Lissajous curve). The path starts at the centre, runs the right lobe clockwise
and the left lobe counter-clockwise, and repeats every ``period``.

Every column is in closed form: ``theta_r = atan2(y', x')`` on a fixed branch (below),
``v_r = |p'|``, ``omega_r = (x' y'' - y' x'') / v_r^2`` and ``v_r'``, ``omega_r'`` from ``p'''``
(:func:`etsmc.references.base.planar_kinematics`). ``v_r > 0`` everywhere (``x' = 0`` only
where ``y' = -2 b w``), and ``omega_r`` changes sign at the crossing: Assumption 1's ``g > 0``
fails there and the theory checks say so.

Branch of the heading: the tangent never points along ``+pi/2`` relative to the figure
(``x' = 0`` forces ``y' < 0``), so ``theta_r = rotation + pi/2 - ((pi/2 - atan2(y', x')) mod
2 pi)`` lies in ``(rotation - 3 pi / 2, rotation + pi / 2)`` and is continuous for every ``t``
(the turning number of a figure-eight is zero: the heading does not wind).
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic.dataclasses import dataclass

from etsmc.components import register
from etsmc.params import STRICT
from etsmc.references.base import (
    MAX_SPEED,
    Angle,
    Coordinate,
    Extent,
    ReferenceKind,
    kinematics,
    planar_kinematics,
)

MAX_PERIOD = 1e9
"""Longest period, s (32 years: a slower figure's speed underflows the turn rate's formula)."""


@register
@dataclass(frozen=True, config=STRICT)
class FigureEightReference(ReferenceKind):
    """Gerono's lemniscate (module docstring) about ``centre``."""

    kind: Literal["figure_eight"] = "figure_eight"
    centre: tuple[Coordinate, Coordinate] = (0.0, 0.0)
    """Centre (the crossing point, where the path starts), ``[x, y]`` (m)."""
    half_width: Extent = 2.0
    """``a``: half the horizontal extent, m."""
    half_height: Extent = 1.0
    """``b``: half the vertical extent, m (``a / 2``: Gerono's lemniscate)."""
    period: Annotated[float, Field(gt=0.0, le=MAX_PERIOD)] = 40.0
    """Time for one full figure, s (``w = 2 pi / period``)."""
    rotation: Angle = 0.0
    """Angle of the figure's horizontal axis, rad."""
    name: ClassVar[str] = "figure_eight"
    end_time: ClassVar[float] = math.inf

    @model_validator(mode="after")
    def _check(self):
        peak = self.peak_speed
        if peak > MAX_SPEED:
            least = self.period * peak / MAX_SPEED
            raise ValueError(f"reference.period = {self.period:g} s makes the figure's peak speed "
                             f"{peak:.4g} m/s, more than the {MAX_SPEED:g} m/s a reference may; "
                             f"the period must be at least {least:.4g} s")
        return self

    @property
    def peak_speed(self) -> float:
        """``sup v_r = w sqrt(a^2 + 4 b^2)``, m/s (at the crossing, where both cosines are 1)."""
        w = 2.0 * math.pi / self.period
        return w * math.hypot(self.half_width, 2.0 * self.half_height)

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """``p, p', p'', p'''`` in the figure's own axes (before ``rotation`` and ``centre``),
        each of shape ``(len(t), 2)``."""
        a, b, w = self.half_width, self.half_height, 2.0 * math.pi / self.period
        s = w * np.asarray(t, dtype=float)
        sin1, cos1, sin2, cos2 = np.sin(s), np.cos(s), np.sin(2.0 * s), np.cos(2.0 * s)
        p = np.column_stack([a * sin1, b * sin2])
        d1 = np.column_stack([a * w * cos1, 2.0 * b * w * cos2])
        d2 = np.column_stack([-a * w**2 * sin1, -4.0 * b * w**2 * sin2])
        d3 = np.column_stack([-a * w**3 * cos1, -8.0 * b * w**3 * cos2])
        return p, d1, d2, d3

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 7)``, columns ``REF_COLUMNS``, all in closed form."""
        t = np.asarray(t, dtype=float)
        if t.shape == (1,):
            return np.array([self.row(float(t[0]))])
        p, d1, d2, d3 = self.derivatives(t)
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        out = np.empty((len(p), 7))
        out[:, 0] = self.centre[0] + c * p[:, 0] - s * p[:, 1]
        out[:, 1] = self.centre[1] + s * p[:, 0] + c * p[:, 1]
        raw = np.arctan2(d1[:, 1], d1[:, 0])
        out[:, 2] = self.rotation + math.pi / 2.0 - np.mod(math.pi / 2.0 - raw, 2.0 * math.pi)
        out[:, 3:] = planar_kinematics(d1, d2, d3)  # rotation changes neither speed nor turn rate
        return out

    def row(self, t: float) -> tuple[float, ...]:
        """The 7 columns at one time ``t`` (s), plain floats: :meth:`sample`'s formulas without
        array work, for the online tracker's one time a step."""
        a, b, w = self.half_width, self.half_height, 2.0 * math.pi / self.period
        s = w * t
        sin1, cos1, sin2, cos2 = math.sin(s), math.cos(s), math.sin(2.0 * s), math.cos(2.0 * s)
        px, py = a * sin1, b * sin2
        x1, y1 = a * w * cos1, 2.0 * b * w * cos2
        c, r = math.cos(self.rotation), math.sin(self.rotation)
        raw = math.atan2(y1, x1)
        theta = self.rotation + math.pi / 2.0 - (math.pi / 2.0 - raw) % (2.0 * math.pi)
        return (self.centre[0] + c * px - r * py, self.centre[1] + r * px + c * py, theta,
                *kinematics(x1, y1, -a * w**2 * sin1, -4.0 * b * w**2 * sin2,
                            -a * w**3 * cos1, -8.0 * b * w**3 * cos2))
