"""Every-step (continuous) triggering: a sample is sent at each engine step."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.params import STRICT


@kernel
def every_step_check(p: np.ndarray, w: np.ndarray, t: float, E, d_hat, E_sent,
                     d_sent, ref: np.ndarray) -> tuple[bool, np.ndarray]:
    """Always an event."""
    return True, w


@register
@dataclass(frozen=True, config=STRICT)
class EveryStep:
    """Continuous (non-event-triggered) operation at the engine step."""

    kind: Literal["every_step"] = "every_step"
    name: ClassVar[str] = "every_step"
    role: ClassVar[str] = "trigger"
    scheduled: ClassVar[bool] = True
    """It sends on a schedule, whatever the error (not a threshold rule)."""

    def pack(self, ctx: Context) -> np.ndarray:
        """No parameters."""
        return np.zeros(0)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    def hold(self, dt: float) -> tuple[float, str]:
        """The command is held for one step ``dt`` (s), and in words
        (:func:`etsmc.conditions.hold_time`)."""
        return dt, f"h = dt = {dt:g} s"

    check = staticmethod(every_step_check)
