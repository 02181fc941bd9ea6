"""Periodic sampling: a sample every ``period`` seconds (rounded to whole engine steps)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.params import STRICT, Positive

L = layout("Periodic", "steps")
"""Packed parameters: the period in whole engine steps."""
W = layout("PeriodicState", "count")
"""The memory: steps since the last event."""


@kernel
def periodic_check(p: np.ndarray, w: np.ndarray, t: float, E, d_hat, E_sent,
                   d_sent, ref: np.ndarray) -> tuple[bool, np.ndarray]:
    """Event every ``p[L.steps]`` steps; ``w[W.count]`` counts steps since the last event
    (updated in place)."""
    count = w[W.count] + 1.0
    if count >= p[L.steps]:
        w[W.count] = 0.0
        return True, w
    w[W.count] = count
    return False, w


@register
@dataclass(frozen=True, config=STRICT)
class Periodic:
    """Periodic sampling with period ``period`` (s)."""

    kind: Literal["periodic"] = "periodic"
    period: Positive = 0.01
    """Sampling period, s; rounded to a whole number (>= 1) of engine steps."""
    name: ClassVar[str] = "periodic"
    role: ClassVar[str] = "trigger"
    scheduled: ClassVar[bool] = True
    """It sends on a schedule, whatever the error (not a threshold rule)."""
    layout: ClassVar = L

    def hold_steps(self, dt: float) -> int:
        """Engine steps between two samples (the command is held that long): the period
        rounded to whole steps, at least one."""
        return max(1, round(self.period / dt))

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([float(self.hold_steps(ctx.dt))], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`W`: no step yet."""
        return np.zeros(1)

    check = staticmethod(periodic_check)
