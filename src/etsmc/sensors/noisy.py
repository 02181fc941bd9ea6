"""A pose sensor with Gaussian noise, quantisation and its own measurement rate (beyond the
article, which assumes exact measurements)."""

from __future__ import annotations

import math
import warnings
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.params import STRICT, NonNegative, StageWarning
from etsmc.randomness import generator

L = layout("NoisySensor", "steps", "std_x", "std_y", "std_theta", "quant_x", "quant_y",
           "quant_theta")
"""Packed parameters: the measurement period in steps, the noise deviation and the quantisation
step of each channel."""
W = layout("NoisySensorState", "x", "y", "theta")
"""The memory: the last measurement, held between measurements."""
Triple = tuple[NonNegative, NonNegative, NonNegative]


@kernel
def _quantise(x: float, step: float) -> float:
    return step * math.floor(x / step + 0.5) if step > 0.0 else x


@kernel
def noisy_measure(p: np.ndarray, w: np.ndarray, k: int, q, noise):
    """``q_meas = Q(q + sigma * noise)`` every ``p[L.steps]`` steps (``Q`` rounds to the
    quantisation step of each channel), held in ``w`` in between."""
    if k % int(p[L.steps]) == 0:
        for i, (kw, ks, kq) in enumerate(((W.x, L.std_x, L.quant_x), (W.y, L.std_y, L.quant_y),
                                          (W.theta, L.std_theta, L.quant_theta))):
            w[kw] = _quantise(q[i] + p[ks] * noise[i], p[kq])
    return w[W.x], w[W.y], w[W.theta]


ROUND_OFF = 1e-12
"""A quantisation step below this (m or rad) is below the spacing of doubles at a pose of a few
thousand metres: it changes nothing."""


@register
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
    role: ClassVar[str] = "sensor"
    layout: ClassVar = L

    def __post_init__(self):
        fine = [(name, q) for name, q in zip(("x", "y", "theta"), self.quantization, strict=True)
                if 0.0 < q < ROUND_OFF]
        if fine:
            name, q = fine[0]
            warnings.warn(f"sensor.quantization of {name} = {q:g} is finer than the round-off of a "
                          f"pose ({ROUND_OFF:g}): it changes nothing; 0 means no quantisation",
                          StageWarning, stacklevel=2)

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        steps = max(1.0, float(round(self.period / ctx.dt))) if self.period > 0.0 else 1.0
        return np.array([steps, *self.noise_std, *self.quantization], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`W`: the true pose, until the first measurement (at ``t = 0``)."""
        return np.array(ctx.q0, dtype=np.float64)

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
