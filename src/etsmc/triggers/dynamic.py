"""Girard's dynamic event-triggering rule: a relative rule with an internal budget ``eta``.

Girard (2015), "Dynamic triggering mechanisms for event-triggered control", IEEE TAC 60(7):
an internal variable ``eta >= 0`` integrates the margin of the static (relative) rule,

``d eta/dt = -lam eta + sigma |E|^2 - |e|^2``,

and a new sample is sent when ``eta + theta (sigma |E|^2 - |e|^2) < 0``. While the static rule
``|e|^2 > sigma |E|^2`` has a margin, ``eta`` grows; a dynamic rule then tolerates a violation
of the static rule for as long as the budget ``eta / theta`` covers it, and so sends fewer
samples. As ``theta -> inf`` (or with ``eta`` held at zero) it is the static rule. Between events
``eta + theta g >= 0`` (``g`` the margin) keeps ``eta`` non-negative. Here:

- the "state" is the posture error (2.2) the controller sees, ``E``; the measurement error is
  ``e = E_sent - E`` (heading difference wrapped); ``|.|`` is the weighted Euclidean norm of
  :mod:`etsmc.triggers.relative` (``c_theta`` m/rad on the heading), so with ``eps = 0`` the
  static rule is the ``relative`` kind with its ``sigma`` equal to ``sqrt(sigma)`` here;
- the optional absolute floor ``eps`` (m) enters the margin as ``g = sigma |E|^2 + eps^2 -
  |e|^2``, in the rule *and* in ``eta``'s equation (a constant term of Girard's ``sigma
  alpha(|x|)``): its static rule is then ``|e|^2 > sigma |E|^2 + eps^2``, the mixed threshold of
  the ``relative`` kind in squared form, and ``eta`` stays non-negative as in the paper. With
  ``eps = 0`` it is Girard's rule exactly;
- ``eta`` is advanced by forward Euler at the control step ``dt`` (``pack`` reads it from the
  context), from the margin after the decision: at an event the sample is sent, ``e`` becomes
  zero and the step integrates ``g = sigma |E|^2 + eps^2``. Forward Euler keeps ``eta >= 0`` by
  itself when ``dt (lam + 1 / theta) <= 1`` (without an event ``g >= -eta / theta``, so
  ``eta_next >= eta (1 - dt lam - dt / theta)``; after one ``g >= 0`` and ``eta_next >= eta (1 -
  dt lam)``). For a coarser step the update is projected onto ``eta >= 0`` (``max(0, .)``),
  where the paper's continuous-time ``eta`` stays: a deviation of the sampled rule only, inactive
  for every step that meets the bound (at Experiment 2's ``dt = 0.002 s`` the defaults give
  ``dt (lam + 1 / theta) = 0.0069``);
- ``d_hat`` is sent with each sample (the packet of (3.43)) but does not enter the rule;
- the paper's equation numbers are not quoted: its text was not available to check them; the
  rule above is the form the paper states for its dynamic triggering mechanism.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.conditions import CheckContext, Row
from etsmc.params import STRICT, NonNegative, Positive, UnitInterval
from etsmc.triggers.relative import error_norms2

L = layout("DynamicTrigger", "sigma", "eps", "c_theta", "lam", "theta", "dt")
"""Packed parameters: ``sigma``, the floor ``eps`` (m), the heading weight ``c_theta`` (m/rad),
the decay rate ``lam`` (1/s), ``theta`` (dimensionless) and the control step ``dt`` (s)."""
W = layout("DynamicTriggerState", "eta")
"""The memory: the internal variable ``eta`` (m^2 s)."""


@kernel
def dynamic_check(p: np.ndarray, w: np.ndarray, t: float, E, d_hat, E_sent, d_sent,
                  ref: np.ndarray) -> tuple[bool, np.ndarray]:
    """Event when ``eta + theta g < 0``, ``g = sigma |E|^2 + eps^2 - |e|^2``, then one
    forward-Euler step of ``d eta/dt = -lam eta + g`` (``g`` after the decision: ``e = 0`` at an
    event; projected onto ``eta >= 0``), updating ``w[W.eta]`` in place: Girard (2015)'s dynamic
    rule (module docstring; layouts :data:`L`, :data:`W`)."""
    nE, ne = error_norms2(p[L.c_theta], E, E_sent)
    budget = p[L.sigma] * nE + p[L.eps] * p[L.eps]
    eta = w[W.eta]
    g = budget - ne
    event = eta + p[L.theta] * g < 0.0
    if event:
        g = budget
    # the projection acts only when dt (lam + 1/theta) > 1 (module docstring)
    w[W.eta] = max(0.0, eta + p[L.dt] * (-p[L.lam] * eta + g))
    return event, w


@register
@dataclass(frozen=True, config=STRICT)
class DynamicTrigger:
    """Girard's dynamic rule with an optional absolute floor; defaults chosen on Experiment 2's
    circle (``docs/stages.md``, "Triggers")."""

    kind: Literal["dynamic"] = "dynamic"
    sigma: UnitInterval = 0.25
    """Weight ``sigma`` of ``|E|^2`` in the margin, in ``(0, 1)`` (dimensionless; the static rule
    is the ``relative`` kind with ``sigma = sqrt(sigma)``)."""
    eps: NonNegative = 0.0
    """Absolute floor, m (``eps^2`` is added to the margin; 0: Girard's rule exactly)."""
    c_theta: Positive = 1.0
    """Weight of the heading in the norm, m/rad."""
    lam: Positive = 0.1
    """Decay rate ``lam`` of ``eta``, 1/s."""
    theta: Positive = 0.3
    """Weight ``theta`` of the margin against ``eta`` in the rule, s (``theta -> inf``: the
    static rule)."""
    eta0: NonNegative = 0.0
    """``eta`` at ``t = 0``, m^2 s."""

    name: ClassVar[str] = "dynamic"
    role: ClassVar[str] = "trigger"
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L` (the control step from ``ctx``)."""
        return np.array([self.sigma, self.eps, self.c_theta, self.lam, self.theta, ctx.dt],
                        dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`W`: ``eta0``."""
        return np.array([self.eta0], dtype=np.float64)

    def loop_conditions(self, ctx: CheckContext) -> list[Row]:
        """Its row of ``etsmc check`` among the sampled loop's: forward Euler keeps ``eta >= 0``
        by itself when ``dt (lam + 1 / theta) <= 1`` (module docstring); above it the update is
        projected onto ``eta >= 0``, a departure from Girard's continuous-time rule."""
        step = ctx.dt * (self.lam + 1.0 / self.theta)
        return [Row("trigger.dynamic.euler", "Dynamic trigger: Euler step keeps eta >= 0",
                    "sampled Girard (2015)", "dt (lam + 1 / theta) <= 1", f"{step:.4g}",
                    step <= 1.0, "eta is projected onto eta >= 0 at each step (not Girard's "
                    "rule); reduce dt or lam, or raise theta", {"value": step})]

    check = staticmethod(dynamic_check)
