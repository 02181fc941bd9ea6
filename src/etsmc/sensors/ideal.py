"""The ideal sensor: the exact pose at every step (the article's assumption)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.params import STRICT


@kernel
def ideal_measure(p: np.ndarray, w: np.ndarray, k: int, q, noise):
    """``q_meas = q``."""
    return q


@dataclass(frozen=True, config=STRICT)
class IdealSensor:
    """Exact pose measurement at every control step."""

    kind: Literal["ideal"] = "ideal"
    name: ClassVar[str] = "ideal"

    def pack(self, dt: float) -> np.ndarray:
        return np.zeros(0)

    def initial_state(self, q0: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    random: ClassVar[bool] = False
    """No random draws (:mod:`etsmc.randomness`)."""

    def noise_table(self, n: int, seed: int = 0) -> np.ndarray:
        """No noise: one row of zeros (the engine reads row 0 for every step)."""
        return np.zeros((1, 3))

    measure = staticmethod(ideal_measure)
