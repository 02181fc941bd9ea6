"""The proposed nonsingular sliding surface and its derivative terms, Eqs. (3.1)-(3.4).

``s = [E_x - lambda omega_r Psi(E_y), E_theta]`` and
``s' = J(E) H(E) + B(E) V + P(E) + B(E) d`` with ``B = [[-1, b], [0, -1]]`` (``det B = 1``).

Surface parameters are packed as ``[lambda, xi, alpha_1, ..., alpha_5]`` (shape ``(7,)``, see
:meth:`SurfaceParams.pack`): ``sp[0]`` is ``lambda`` and ``sp[1:]`` the coefficient array of
:mod:`etsmc.functions`. Vectors are tuples of floats.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.functions import pi_, psi, psi_coefficients
from etsmc.params import STRICT

Vec2 = tuple[float, float]


@dataclass(frozen=True, config=STRICT)
class SurfaceParams:
    """Sliding-surface parameters, Table 1 ("sliding surface")."""

    xi: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.5
    """Inner breakpoint of ``Psi`` (2.6), dimensionless, ``0 < xi < 1``."""
    lam: Annotated[float, Field(gt=0.0)] = 1.0
    """``lambda`` of (3.1), s."""
    alpha3: Annotated[float, Field(gt=0.0)] = 1.0
    """Free gain ``alpha_3`` of (2.9), ``> 0``."""
    k1: Annotated[float, Field(ge=0.0)] = 0.5
    """``k_1`` of Table 1. It appears in no equation of the proposed design and is unused
    (NOTES item 7, deviation D6 in ``docs/reproduction.md``); kept so Table 1 can be written."""

    def pack(self) -> np.ndarray:
        """Packed array ``[lambda, xi, alpha_1..alpha_5]``."""
        return np.concatenate([[self.lam], psi_coefficients(self.xi, self.alpha3)])


@kernel
def sliding_variable(E, wr: float, sp: np.ndarray) -> Vec2:
    """Sliding variable ``s``, Eq. (3.1)."""
    return E[0] - sp[0] * wr * psi(E[1], sp[1:]), E[2]


@kernel
def coefficient_b(E, wr: float, sp: np.ndarray) -> float:
    """``b = E_y + lambda omega_r E_x Pi(E_y)``, Eq. (3.4); the (1,2) entry of ``B(E)``."""
    return E[1] + sp[0] * wr * E[0] * pi_(E[1], sp[1:])


@kernel
def drift(E, ref: np.ndarray, sp: np.ndarray) -> Vec2:
    """``J(E) H(E) + P(E)``, Eqs. (3.3)-(3.4).

    ``ref`` is one row of the sampled reference (:data:`etsmc.reference.REF_COLUMNS`).
    """
    vr, wr, dwr = ref[3], ref[4], ref[6]
    lam = sp[0]
    a = -lam * wr * pi_(E[1], sp[1:])
    return (vr * math.cos(E[2]) + a * vr * math.sin(E[2]) - lam * dwr * psi(E[1], sp[1:]), wr)


@kernel
def surface_terms(E, ref: np.ndarray, sp: np.ndarray):
    """``(s_1, s_2, b, g_1, g_2)``: (3.1), (3.4) and ``g = J H + P`` (3.3) with ``Psi(E_y)``,
    ``Pi(E_y)``, ``cos E_theta`` and ``sin E_theta`` evaluated once (the same expressions as
    :func:`sliding_variable`, :func:`coefficient_b` and :func:`drift`)."""
    vr, wr, dwr = ref[3], ref[4], ref[6]
    lam = sp[0]
    psi_y = psi(E[1], sp[1:])
    pi_y = pi_(E[1], sp[1:])
    g1 = vr * math.cos(E[2]) - lam * wr * pi_y * vr * math.sin(E[2]) - lam * dwr * psi_y
    return E[0] - lam * wr * psi_y, E[2], E[1] + lam * wr * E[0] * pi_y, g1, wr


@kernel
def apply_b(u, b: float) -> Vec2:
    """``B(E) u`` with ``B = [[-1, b], [0, -1]]``, Eq. (3.3)."""
    return -u[0] + b * u[1], -u[1]


@kernel
def apply_b_inverse(u, b: float) -> Vec2:
    """``B(E)^-1 u`` with ``B^-1 = [[-1, -b], [0, -1]]`` (``det B = 1``, Remark 10)."""
    return -u[0] - b * u[1], -u[1]
