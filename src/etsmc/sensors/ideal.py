"""The ideal sensor: the exact pose at every step (the article's assumption)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.params import STRICT


@kernel
def ideal_measure(p: np.ndarray, w: np.ndarray, k: int, q, noise):
    """``q_meas = q``."""
    return q


@register
@dataclass(frozen=True, config=STRICT)
class IdealSensor:
    """Exact pose measurement at every control step."""

    kind: Literal["ideal"] = "ideal"
    name: ClassVar[str] = "ideal"
    passthrough: ClassVar[bool] = True
    """Its output is its input: the loop skips its kernel (its code is -1)."""
    role: ClassVar[str] = "sensor"

    def pack(self, ctx: Context) -> np.ndarray:
        """No parameters."""
        return np.zeros(0)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    random: ClassVar[bool] = False
    """No random draws (:mod:`etsmc.randomness`)."""

    def noise_table(self, n: int, seed: int = 0) -> np.ndarray:
        """No noise: one row of zeros (the engine reads row 0 for every step)."""
        return np.zeros((1, 3))

    measure = staticmethod(ideal_measure)
