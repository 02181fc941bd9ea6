"""A pose sensor with Gaussian noise, quantisation and its own measurement rate (beyond the
article, which assumes exact measurements)."""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.params import STRICT, NonNegative
from etsmc.randomness import generator

# Packed parameters: p = [P_STEPS, P_STD + (0, 1, 2), P_QUANT + (0, 1, 2)]
P_STEPS, P_STD, P_QUANT = 0, 1, 4
Triple = tuple[NonNegative, NonNegative, NonNegative]


@kernel
def _quantise(x: float, step: float) -> float:
    return step * math.floor(x / step + 0.5) if step > 0.0 else x


@kernel
def noisy_measure(p: np.ndarray, w: np.ndarray, k: int, q, noise):
    """``q_meas = Q(q + sigma * noise)`` every ``p[P_STEPS]`` steps (``Q`` rounds to the
    quantisation step of each channel), held in ``w`` in between."""
    if k % int(p[P_STEPS]) == 0:
        for i in range(3):
            w[i] = _quantise(q[i] + p[P_STD + i] * noise[i], p[P_QUANT + i])
    return w[0], w[1], w[2]


@dataclass(frozen=True, config=STRICT)
class NoisySensor:
    """Pose measurement ``(x, y, theta)`` with independent Gaussian noise per channel,
    quantisation and a measurement period; seeded, so a run is reproducible."""

    kind: Literal["noisy"] = "noisy"
    noise_std: Triple = (0.0, 0.0, 0.0)
    """Standard deviation of the noise on ``x``, ``y`` (m) and ``theta`` (rad)."""
    quantization: Triple = (0.0, 0.0, 0.0)
    """Quantisation step of ``x``, ``y`` (m) and ``theta`` (rad); 0 for none."""
    period: Annotated[float, Field(ge=0.0)] = 0.0
    """Measurement period, s; 0 for every control step. Rounded to whole control steps; the last
    measurement is held in between."""
    seed: Annotated[int, Field(ge=0)] = 0
    """The sensor's own seed: with the run's ``simulation.seed`` it picks the noise's
    realisation (:mod:`etsmc.randomness`)."""
    name: ClassVar[str] = "noisy"

    def pack(self, dt: float) -> np.ndarray:
        steps = max(1.0, float(round(self.period / dt))) if self.period > 0.0 else 1.0
        return np.array([steps, *self.noise_std, *self.quantization], dtype=np.float64)

    def initial_state(self, q0: np.ndarray) -> np.ndarray:
        return np.array(q0, dtype=np.float64)

    @property
    def random(self) -> bool:
        """Whether the sensor draws random numbers (a noise of non-zero deviation)."""
        return any(s > 0.0 for s in self.noise_std)

    def noise_table(self, n: int, seed: int = 0) -> np.ndarray:
        """Standard-normal draws of a run of seed ``seed``, shape ``(n, 3)`` (one row of zeros
        when the noise is off): stream ``sensor`` of :mod:`etsmc.randomness`."""
        if not self.random:
            return np.zeros((1, 3))
        return generator(seed, "sensor", self.seed).standard_normal((n, 3))

    measure = staticmethod(noisy_measure)
