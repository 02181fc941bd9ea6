"""The unicycle reference: ``q_r(0)`` and velocity signals ``v_r(t)``, ``omega_r(t)`` (Section 4).

The article's circle (Experiment 1) is ``v_r = 0.7`` m/s, ``omega_r = 0.6`` rad/s from
``q_r(0) = 0``: the defaults. Sampling delegates to :class:`etsmc.reference.Reference`, so that
a scenario without ``kind`` gives the same numbers as before the reference kinds existed. The
record builds that generator once and keeps it (with the pose table of a time-varying profile,
:class:`etsmc.reference.DensePose`): sampling one time costs the same at any ``t``.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import ClassVar, Literal

import numpy as np
from pydantic import model_validator
from pydantic.dataclasses import dataclass

from etsmc.components import register
from etsmc.params import STRICT
from etsmc.reference import Reference
from etsmc.references.base import (
    MAX_FREQUENCY,
    MAX_SPEED,
    MAX_TURN_RATE,
    Angle,
    Coordinate,
    ReferenceBounds,
    ReferenceKind,
    widened_bounds,
)
from etsmc.references.signal_spec import SignalSpec
from etsmc.signals import Signal


@register
@dataclass(frozen=True, config=STRICT)
class UnicycleReference(ReferenceKind):
    """A unicycle driven by ``v_r(t)``, ``omega_r(t)`` from ``q_r(0)`` (the default kind)."""

    kind: Literal["unicycle"] = "unicycle"
    initial_pose: tuple[Coordinate, Coordinate, Angle] = (0.0, 0.0, 0.0)
    """``q_r(0) = [x_r, y_r, theta_r]`` (m, m, rad)."""
    v: SignalSpec = SignalSpec(constant=0.7)
    """``v_r(t)``, m/s (Section 4: 0.7)."""
    omega: SignalSpec = SignalSpec(constant=0.6)
    """``omega_r(t)``, rad/s (Section 4: 0.6)."""
    name: ClassVar[str] = "unicycle"
    end_time: ClassVar[float] = math.inf

    @model_validator(mode="after")
    def _check(self):
        for key, spec, limit, unit in (("v", self.v, MAX_SPEED, "m/s"),
                                       ("omega", self.omega, MAX_TURN_RATE, "rad/s")):
            peak = abs(spec.constant) + sum(abs(s.amplitude) for s in spec.sinusoids)
            if peak > limit:
                raise ValueError(f"reference.{key}: |constant| + the sum of |amplitude| = "
                                 f"{peak:.4g} {unit}, more than the {limit:g} {unit} a reference "
                                 "may")
            for i, s in enumerate(spec.sinusoids):
                if s.frequency > MAX_FREQUENCY:
                    raise ValueError(f"reference.{key}.sinusoids.{i}.frequency = "
                                     f"{s.frequency:g} rad/s, more than the {MAX_FREQUENCY:g} "
                                     "rad/s a reference signal may")
        return self

    def generator(self) -> Reference:
        """The :class:`etsmc.reference.Reference` this record describes (built once)."""
        return self._generator

    @cached_property
    def _generator(self) -> Reference:
        return Reference(np.array(self.initial_pose, dtype=float),
                         Signal.from_channels([self.v.channel()]),
                         Signal.from_channels([self.omega.channel()]))

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference at the times ``t`` (any, on the grid or not): shape ``(len(t), 7)``,
        columns ``REF_COLUMNS``."""
        return self._generator.sample(t)

    def bounds(self, duration: float, n: int) -> ReferenceBounds:
        """Assumption 1's bounds over ``[0, duration]`` from ``n`` samples of the signals,
        widened by the signals' exact rate bounds (sums of ``|amplitude| frequency^k``) times
        ``h / 2``: true bounds, not samples."""
        ref = self.generator()
        t = np.linspace(0.0, duration, n)
        return widened_bounds(t, duration / (n - 1), ref.v.values(t)[:, 0],
                              ref.omega.values(t)[:, 0], ref.omega.rates(t)[:, 0],
                              float(ref.v.rate_bound()[0]), float(ref.omega.rate_bound()[0]),
                              float(np.sum(np.abs(ref.omega.amp * ref.omega.freq**2))))
