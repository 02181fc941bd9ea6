"""Tabuada's relative event-triggering rule, with an absolute floor (the mixed threshold).

Tabuada (2007), "Event-triggered real-time scheduling of stabilizing control tasks", IEEE TAC
52(9): a new sample is sent when the measurement error reaches a fraction ``sigma`` of the state,
``|e| >= sigma |x|`` (``sigma`` in ``(0, 1)``), so that the decrease of an ISS-Lyapunov function
is kept between events. The paper's equation numbers are not quoted: its text was not available
to check them. Here:

- the "state" is the posture error (2.2) the controller sees, ``E = (E_x, E_y, E_theta)``, not
  the robot's pose (tracking, not stabilisation of the origin); the measurement error is
  ``e = E_sent - E``, the heading difference wrapped to ``(-pi, pi]``;
- the norm is the weighted Euclidean norm ``|E| = sqrt(E_x^2 + E_y^2 + (c_theta E_theta)^2)``
  (:func:`weighted_norm2`), ``c_theta`` in m/rad turning the heading into a length;
- an event when ``|e| > sigma |E| + eps``: the absolute floor ``eps`` (m) is the usual practical
  form of the rule (a *mixed* threshold). Without it (``eps = 0``) the threshold shrinks with
  ``E``, and as ``E -> 0`` (or whenever measurement noise and the disturbance keep ``E`` near
  zero) the rule sends at almost every step; with it, the rule sends no sample while ``|e| <=
  eps``, and Tabuada's asymptotic guarantee becomes convergence to a neighbourhood of size
  ``O(eps)``;
- the observer's estimate ``d_hat`` is sent with each sample (the packet of (3.43)) but does not
  enter the rule: only the error the controller sees is compared.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.functions import wrap_angle
from etsmc.params import STRICT, NonNegative, Positive, UnitInterval

L = layout("RelativeTrigger", "sigma", "eps", "c_theta")
"""Packed parameters: the fraction ``sigma``, the floor ``eps`` (m) and the heading weight
``c_theta`` (m/rad)."""


@kernel
def weighted_norm2(x: float, y: float, theta: float, c_theta: float) -> float:
    """Squared weighted norm ``x^2 + y^2 + (c_theta theta)^2`` of a posture error (m^2)."""
    h = c_theta * theta
    return x * x + y * y + h * h


@kernel
def error_norms2(c_theta: float, E, E_sent) -> tuple[float, float]:
    """``(|E|^2, |e|^2)``, the squared weighted norms of the posture error (2.2) ``E`` and of the
    measurement error ``e = E_sent - E`` (heading difference wrapped), m^2."""
    nE = weighted_norm2(E[0], E[1], E[2], c_theta)
    ne = weighted_norm2(E_sent[0] - E[0], E_sent[1] - E[1], wrap_angle(E_sent[2] - E[2]),
                        c_theta)
    return nE, ne


@kernel
def relative_check(p: np.ndarray, w: np.ndarray, t: float, E, d_hat, E_sent, d_sent,
                   ref: np.ndarray) -> tuple[bool, np.ndarray]:
    """Event when ``|e| > sigma |E| + eps``: Tabuada (2007)'s relative rule with an absolute
    floor (module docstring; layout :data:`L`)."""
    nE, ne = error_norms2(p[L.c_theta], E, E_sent)
    return math.sqrt(ne) > p[L.sigma] * math.sqrt(nE) + p[L.eps], w


@register
@dataclass(frozen=True, config=STRICT)
class RelativeTrigger:
    """Tabuada's relative threshold with an absolute floor, ``|e| > sigma |E| + eps``; defaults
    chosen on Experiment 2's circle (``docs/stages.md``, "Triggers")."""

    kind: Literal["relative"] = "relative"
    sigma: UnitInterval = 0.3
    """Fraction ``sigma`` of the error norm, in ``(0, 1)`` (dimensionless)."""
    eps: NonNegative = 0.001
    """Absolute floor of the threshold, m (0: Tabuada's pure relative rule)."""
    c_theta: Positive = 1.0
    """Weight of the heading in the norm, m/rad."""

    name: ClassVar[str] = "relative"
    role: ClassVar[str] = "trigger"
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.sigma, self.eps, self.c_theta], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    check = staticmethod(relative_check)
