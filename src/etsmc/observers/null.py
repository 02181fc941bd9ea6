"""The null observer: no disturbance compensation (``d_hat = 0``)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.params import STRICT


@kernel
def _estimate(p: np.ndarray, z: np.ndarray, t: float, E: np.ndarray,
              ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(2), np.full(2, np.nan)


@kernel
def _advance(p: np.ndarray, z: np.ndarray, t: float, E: np.ndarray, ref: np.ndarray,
             V: np.ndarray, dt: float) -> np.ndarray:
    return z.copy()


@dataclass(frozen=True, config=STRICT)
class NullObserver:
    """Estimate zero; lets the engine run a controller without compensation and without an ``if``."""

    kind: Literal["none"] = "none"
    name: ClassVar[str] = "none"

    def pack(self, surface) -> np.ndarray:
        return np.zeros(0)

    def initial_state(self, surface, E0: np.ndarray, ref0: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    estimate = staticmethod(_estimate)
    advance = staticmethod(_advance)
