"""Periodic sampling: a sample every ``period`` seconds (rounded to whole engine steps)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.params import STRICT, Positive


@kernel
def periodic_check(p: np.ndarray, w: np.ndarray, t: float, E, d_hat, E_sent,
                   d_sent, ref: np.ndarray) -> tuple[bool, np.ndarray]:
    """Event every ``p[0]`` steps; ``w[0]`` counts steps since the last event (updated in
    place)."""
    count = w[0] + 1.0
    if count >= p[0]:
        w[0] = 0.0
        return True, w
    w[0] = count
    return False, w


@dataclass(frozen=True, config=STRICT)
class Periodic:
    """Periodic sampling with period ``period`` (s)."""

    kind: Literal["periodic"] = "periodic"
    period: Positive = 0.01
    """Sampling period, s; rounded to a whole number (>= 1) of engine steps."""
    name: ClassVar[str] = "periodic"

    def hold_steps(self, dt: float) -> int:
        """Engine steps between two samples (the command is held that long): the period
        rounded to whole steps, at least one."""
        return max(1, round(self.period / dt))

    def pack(self, dt: float, surface=None) -> np.ndarray:
        return np.array([float(self.hold_steps(dt))], dtype=np.float64)

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)

    check = staticmethod(periodic_check)
