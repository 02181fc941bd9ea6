"""The article's event-triggering rule, Eqs. (3.43)-(3.44).

Measurement error (3.43):
``eta = |E_x - E_x_k| + (2 lambda omega_m alpha_3 / xi^2) |E_y - E_y_k| + |E_theta - E_theta_k|
+ |d_hat_1 - d_1_k| + |d_hat_2 - d_2_k|``, with ``(E_k, d_k)`` the values sent at the last event.
No event while ``eta <= delta`` (3.44); an event (a new transmission) as soon as ``eta > delta``.

The weight of ``|E_y - E_y_k|`` is the Lipschitz constant of ``lambda omega_m Psi`` from (A.5)
times ``1/xi`` as printed in (3.43); ``omega_m`` is the bound of Assumption 1 (a parameter:
Experiment 2 gives ``omega_max = 0.6``). The heading difference is wrapped to ``(-pi, pi]``.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.conditions import CheckContext, Row
from etsmc.functions import wrap_angle
from etsmc.params import STRICT, Positive

L = layout("ArticleTrigger", "delta", "weight")
"""Packed parameters: the threshold ``delta`` of (3.44) and the weight of (3.43)."""


@kernel
def measurement_error(p: np.ndarray, E, d_hat, E_sent, d_sent) -> float:
    """``eta(t)`` of (3.43); ``p[L.weight]`` is the weight ``2 lambda omega_m alpha_3 / xi^2``."""
    return (abs(E[0] - E_sent[0]) + p[L.weight] * abs(E[1] - E_sent[1])
            + abs(wrap_angle(E[2] - E_sent[2])) + abs(d_hat[0] - d_sent[0])
            + abs(d_hat[1] - d_sent[1]))


@kernel
def article_check(p: np.ndarray, w: np.ndarray, t: float, E, d_hat, E_sent, d_sent,
                  ref: np.ndarray) -> tuple[bool, np.ndarray]:
    """Event when ``eta(t) > delta``, Eq. (3.44) (layout :data:`L`)."""
    return measurement_error(p, E, d_hat, E_sent, d_sent) > p[L.delta], w


@register
@dataclass(frozen=True, config=STRICT)
class ArticleTrigger:
    """Threshold rule (3.43)-(3.44); defaults from Experiment 2."""

    kind: Literal["article"] = "article"
    delta: Positive = 0.02
    """Threshold ``delta`` of (3.44) (Experiment 2: 0.02)."""
    omega_m: Positive = 0.6
    """Bound ``omega_m`` on ``|omega_r|`` in the weight of (3.43), rad/s (Experiment 2: 0.6)."""

    name: ClassVar[str] = "article"
    role: ClassVar[str] = "trigger"
    layout: ClassVar = L

    def weight(self, surface) -> float:
        """``2 lambda omega_m alpha_3 / xi^2`` of (3.43)."""
        # / xi / xi: a xi whose square underflows gives an infinite weight, not a ZeroDivisionError
        return 2.0 * surface.lam * self.omega_m * surface.alpha3 / surface.xi / surface.xi

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.delta, self.weight(ctx.surface)])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    def conditions(self, ctx: CheckContext) -> list[Row]:
        """(3.43)'s ``omega_m``, Theorem 4 (3.45) and Theorem 5 (3.49)
        (:func:`etsmc.triggers.article_conditions.conditions`)."""
        from etsmc.triggers import article_conditions

        return article_conditions.conditions(self, ctx)

    check = staticmethod(article_check)
