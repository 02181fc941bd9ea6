"""The ideal actuator: the robot applies exactly what the controller commands (the article's
assumption: any command, Experiment 2's 6.8 m/s included)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.params import STRICT


@kernel
def ideal_apply(p: np.ndarray, w: np.ndarray, t: float, V, dt: float):
    """``V_applied = V``."""
    return V


@dataclass(frozen=True, config=STRICT)
class IdealActuator:
    """No limits, no faults."""

    kind: Literal["ideal"] = "ideal"
    name: ClassVar[str] = "ideal"

    def pack(self, dt: float) -> np.ndarray:
        return np.ones(1)  # p[0] = 1: the observer sees the applied command (the same here)

    def initial_state(self, velocity=(0.0, 0.0)) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    apply = staticmethod(ideal_apply)
