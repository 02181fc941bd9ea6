"""The ideal actuator: the robot applies exactly what the controller commands (the article's
assumption: any command, Experiment 2's 6.8 m/s included)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.params import STRICT


@kernel
def ideal_apply(p: np.ndarray, w: np.ndarray, t: float, V, dt: float):
    """``V_applied = V``."""
    return V


@register
@dataclass(frozen=True, config=STRICT)
class IdealActuator:
    """No limits, no faults."""

    kind: Literal["ideal"] = "ideal"
    name: ClassVar[str] = "ideal"
    passthrough: ClassVar[bool] = True
    """Its output is its input: the loop skips its kernel (its code is -1)."""
    role: ClassVar[str] = "actuator"

    def pack(self, ctx: Context) -> np.ndarray:
        """``[observer_sees]`` (:data:`etsmc.actuators.limited.L`'s first offset, read by the
        engine): 1, the observer sees the applied command (the same here)."""
        return np.ones(1)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    apply = staticmethod(ideal_apply)
