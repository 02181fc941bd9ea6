"""The proposed nonsingular sliding surface and its derivative terms, Eqs. (3.1)-(3.4).

``s = [E_x - lambda omega_r Psi(E_y), E_theta]`` and
``s' = J(E) H(E) + B(E) V + P(E) + B(E) d`` with ``B = [[-1, b], [0, -1]]`` (``det B = 1``).

Surface parameters are packed as ``[lambda, xi, alpha_1, ..., alpha_5]`` (shape ``(7,)``, see
:func:`surface_array`): ``sp[0]`` is ``lambda`` and ``sp[1:]`` the coefficient array of
:mod:`etsmc.functions`.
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


def surface_array(p: SurfaceParams) -> np.ndarray:
    """Packed surface array of ``p`` (see module docstring)."""
    return p.pack()


@kernel
def sliding_variable(E: np.ndarray, wr: float, sp: np.ndarray) -> np.ndarray:
    """Sliding variable ``s``, Eq. (3.1); shape ``(2,)``."""
    s = np.empty(2)
    s[0] = E[0] - sp[0] * wr * psi(E[1], sp[1:])
    s[1] = E[2]
    return s


@kernel
def coefficient_b(E: np.ndarray, wr: float, sp: np.ndarray) -> float:
    """``b = E_y + lambda omega_r E_x Pi(E_y)``, Eq. (3.4); the (1,2) entry of ``B(E)``."""
    return E[1] + sp[0] * wr * E[0] * pi_(E[1], sp[1:])


@kernel
def drift(E: np.ndarray, ref: np.ndarray, sp: np.ndarray) -> np.ndarray:
    """``J(E) H(E) + P(E)``, Eqs. (3.3)-(3.4); shape ``(2,)``.

    ``ref`` is one row of the sampled reference (:data:`etsmc.reference.REF_COLUMNS`).
    """
    vr, wr, dwr = ref[3], ref[4], ref[6]
    lam = sp[0]
    a = -lam * wr * pi_(E[1], sp[1:])
    out = np.empty(2)
    out[0] = vr * math.cos(E[2]) + a * vr * math.sin(E[2]) - lam * dwr * psi(E[1], sp[1:])
    out[1] = wr
    return out


@kernel
def apply_b(u: np.ndarray, b: float) -> np.ndarray:
    """``B(E) u`` with ``B = [[-1, b], [0, -1]]``, Eq. (3.3)."""
    out = np.empty(2)
    out[0] = -u[0] + b * u[1]
    out[1] = -u[1]
    return out


@kernel
def apply_b_inverse(u: np.ndarray, b: float) -> np.ndarray:
    """``B(E)^-1 u`` with ``B^-1 = [[-1, -b], [0, -1]]`` (``det B = 1``, Remark 10)."""
    out = np.empty(2)
    out[0] = -u[0] - b * u[1]
    out[1] = -u[1]
    return out
