"""The proposed nonsingular sliding surface and its derivative terms, Eqs. (3.1)-(3.4).

``s = [E_x - lambda omega_r Psi(E_y), E_theta]`` and
``s' = J(E) H(E) + B(E) V + P(E) + B(E) d`` with ``B = [[-1, b], [0, -1]]`` (``det B = 1``).

Surface parameters are packed as ``[lambda, xi, alpha_1, ..., alpha_5]`` (layout :data:`SURFACE`,
see :meth:`SurfaceParams.pack`). The kernels read only those offsets, so a component passes its
whole packed parameter array when the surface comes first in it (its layout includes
:data:`SURFACE` first; no slice: in compiled code every array view costs two atomic
reference-count updates). Vectors are tuples of floats; a reference row is read by the names of
:data:`etsmc.reference.REF`.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components.contract import layout
from etsmc.functions import pi_, psi, psi_coefficients
from etsmc.params import STRICT
from etsmc.reference import REF

Vec2 = tuple[float, float]
SURFACE = layout("Surface", "lam", "xi", "alpha1", "alpha2", "alpha3", "alpha4", "alpha5")
"""Offsets of the packed surface: ``lambda`` of (3.1), then ``(xi, alpha_1, ..., alpha_5)`` of
``Psi`` (2.6)-(2.11)."""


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
    (article notes, item 7, deviation D6 in ``docs/reproduction.md``); kept so Table 1 can be
    written."""

    def pack(self) -> np.ndarray:
        """Packed array ``[lambda, xi, alpha_1..alpha_5]``."""
        return np.concatenate([[self.lam], psi_coefficients(self.xi, self.alpha3)])


@kernel
def coefficients(sp: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """The coefficients ``(xi, alpha_1, ..., alpha_5)`` of ``Psi`` in a packed surface array."""
    return (sp[SURFACE.xi], sp[SURFACE.alpha1], sp[SURFACE.alpha2], sp[SURFACE.alpha3],
            sp[SURFACE.alpha4], sp[SURFACE.alpha5])


@kernel
def _s1(E, wr: float, lam: float, psi_y: float) -> float:
    """``s_1 = E_x - lambda omega_r Psi(E_y)``, Eq. (3.1), given ``Psi(E_y)``."""
    return E[0] - lam * wr * psi_y


@kernel
def _b(E, wr: float, lam: float, pi_y: float) -> float:
    """``b = E_y + lambda omega_r E_x Pi(E_y)``, Eq. (3.4), given ``Pi(E_y)``."""
    return E[1] + lam * wr * E[0] * pi_y


@kernel
def _g1(E, ref: np.ndarray, lam: float, psi_y: float, pi_y: float) -> float:
    """First row of ``J H + P``, Eqs. (3.3)-(3.4) with ``a = -lambda omega_r Pi(E_y)``."""
    vr, wr, dwr = ref[REF.v_r], ref[REF.omega_r], ref[REF.omega_r_dot]
    a = -lam * wr * pi_y
    return vr * math.cos(E[2]) + a * vr * math.sin(E[2]) - lam * dwr * psi_y


@kernel
def sliding_variable(E, wr: float, sp: np.ndarray) -> Vec2:
    """Sliding variable ``s``, Eq. (3.1)."""
    return _s1(E, wr, sp[SURFACE.lam], psi(E[1], coefficients(sp))), E[2]


@kernel
def coefficient_b(E, wr: float, sp: np.ndarray) -> float:
    """``b = E_y + lambda omega_r E_x Pi(E_y)``, Eq. (3.4); the (1,2) entry of ``B(E)``."""
    return _b(E, wr, sp[SURFACE.lam], pi_(E[1], coefficients(sp)))


@kernel
def drift(E, ref: np.ndarray, sp: np.ndarray) -> Vec2:
    """``J(E) H(E) + P(E)``, Eqs. (3.3)-(3.4).

    ``ref`` is one row of the sampled reference (:data:`etsmc.reference.REF_COLUMNS`).
    """
    c = coefficients(sp)
    return _g1(E, ref, sp[SURFACE.lam], psi(E[1], c), pi_(E[1], c)), ref[REF.omega_r]


@kernel
def surface_terms(E, ref: np.ndarray, sp: np.ndarray):
    """``(s_1, s_2, b, g_1, g_2)``: :func:`sliding_variable`, :func:`coefficient_b` and
    :func:`drift` together, with ``Psi(E_y)`` and ``Pi(E_y)`` evaluated once."""
    c = coefficients(sp)
    psi_y = psi(E[1], c)
    pi_y = pi_(E[1], c)
    wr, lam = ref[REF.omega_r], sp[SURFACE.lam]
    return (_s1(E, wr, lam, psi_y), E[2], _b(E, wr, lam, pi_y), _g1(E, ref, lam, psi_y, pi_y),
            wr)


@kernel
def apply_b(u, b: float) -> Vec2:
    """``B(E) u`` with ``B = [[-1, b], [0, -1]]``, Eq. (3.3)."""
    return -u[0] + b * u[1], -u[1]


@kernel
def apply_b_inverse(u, b: float) -> Vec2:
    """``B(E)^-1 u`` with ``B^-1 = [[-1, -b], [0, -1]]`` (``det B = 1``, Remark 10)."""
    return -u[0] - b * u[1], -u[1]
