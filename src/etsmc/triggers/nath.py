"""Event-triggering rule of Nath et al. [33], *reconstructed* (article notes, item 11, D15).

The article gives only the form of the rule (Remark 10): a threshold ``beta(t) <= alpha +
gamma(x_e, y_e, v_r)`` that is enlarged near the singularity of Nath's input matrix, whose
determinant is ``Delta = lambda + v_r x_e / (1 + y_e^2)``. Reconstruction used here:

- measurement error ``beta = |x_e - x_e_k| + |y_e - y_e_k| + c_3 |theta_e - theta_e_k|``;
- base threshold ``alpha = rho`` (0.05 in Experiment 2);
- enlargement ``gamma = varpi (1 - min(|Delta|, lambda) / lambda)``, in ``[0, varpi]``: zero while
  ``|Delta| >= lambda`` and ``varpi`` at the singularity (``varpi = 0.5``).

An event when ``beta > alpha + gamma``. Every choice above is ours, not Nath's; results with
this rule are labelled "Nath (reconstruction)" everywhere.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.functions import wrap_angle
from etsmc.params import STRICT, NonNegative, Positive
from etsmc.reference import REF

L = layout("NathTrigger", "alpha", "varpi", "lam", "c3")
"""Packed parameters of the reconstruction (module docstring)."""


@kernel
def nath_threshold(p: np.ndarray, E, vr: float) -> float:
    """``alpha + gamma(x_e, y_e, v_r)`` (module docstring; layout :data:`L`)."""
    lam = p[L.lam]
    det = abs(lam + vr * E[0] / (1.0 + E[1] * E[1]))
    return p[L.alpha] + p[L.varpi] * (1.0 - min(det, lam) / lam)


@kernel
def nath_check(p: np.ndarray, w: np.ndarray, t: float, E, d_hat, E_sent, d_sent,
               ref: np.ndarray) -> tuple[bool, np.ndarray]:
    """Event when ``beta(t) > alpha + gamma`` (reconstruction, module docstring)."""
    beta = (abs(E[0] - E_sent[0]) + abs(E[1] - E_sent[1])
            + p[L.c3] * abs(wrap_angle(E[2] - E_sent[2])))
    return beta > nath_threshold(p, E, ref[REF.v_r]), w


@register
@dataclass(frozen=True, config=STRICT)
class NathTrigger:
    """Reconstructed Nath et al. rule; defaults from Experiment 2's parameter list."""

    kind: Literal["nath"] = "nath"
    rho: Positive = 0.05
    """Base threshold ``alpha`` (the article's ``rho = 0.05``)."""
    varpi: NonNegative = 0.5
    """Enlargement near the singularity (the article's ``varpi = 0.5``)."""
    lam: Positive = 1.0
    """``lambda`` of Nath's surface (1)."""
    c3: Positive = 1.0
    """Weight of the heading error in ``beta`` (the article's ``c_3 = 1``)."""

    name: ClassVar[str] = "nath"
    role: ClassVar[str] = "trigger"
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.rho, self.varpi, self.lam, self.c3])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    check = staticmethod(nath_check)
