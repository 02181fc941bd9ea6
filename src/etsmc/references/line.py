"""A straight line at constant speed.

``omega_r = 0`` everywhere, so Assumption 1 (``|omega_r| > g > 0``) fails: surface (3.1) loses
``E_y`` and the theory checks say so before a run. The kind is kept because a straight line is the
first thing one drives a robot along, and the failure is worth seeing.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc.components import register
from etsmc.params import STRICT
from etsmc.references.base import Angle, Coordinate, ReferenceKind, Speed


@register
@dataclass(frozen=True, config=STRICT)
class LineReference(ReferenceKind):
    """``p(t) = start + speed t (cos heading, sin heading)``."""

    kind: Literal["line"] = "line"
    start: tuple[Coordinate, Coordinate] = (0.0, 0.0)
    """Position at ``t = 0``, ``[x, y]`` (m)."""
    heading: Angle = 0.0
    """Direction of travel ``theta_r``, rad."""
    speed: Speed = 0.5
    """``v_r``, m/s."""
    name: ClassVar[str] = "line"
    end_time: ClassVar[float] = math.inf

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 7)``: the pose in closed form, ``v_r = speed``, every rate zero."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((len(t), 7))
        out[:, 0] = self.start[0] + self.speed * math.cos(self.heading) * t
        out[:, 1] = self.start[1] + self.speed * math.sin(self.heading) * t
        out[:, 2] = self.heading
        out[:, 3] = self.speed
        return out



