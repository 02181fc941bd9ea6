"""Finite-time controller (FC) of the article's reference [35], Eqs. (4.5)-(4.6).

``V_c = Phi_1^+ (R (-k sig(e)^gamma - Phi_3 e) - Phi_2) - delta_hat``.

Reading of the symbols (the article does not define ``e``): ``e = q_r - q`` is the world-frame
error (heading wrapped), so that ``R e = E`` (2.2). Since ``R Phi_3 e = Phi_3 E``, the bracket is
the body-frame rate ``E'`` that makes the world-frame error obey ``e' = -k sig(e)^gamma``
(``E' = R e' + R' e`` with ``R' e = -Phi_3 E``); ``Phi_1^+`` is the pseudo-inverse of the input
matrix ``[[-1, 0], [0, 0], [0, -1]]`` of (2.3) and keeps the ``E_x`` and ``E_theta`` rows.

**Algebraic loop (article notes, item 11, deviation D11).** ``Phi_2`` and ``Phi_3`` contain
``omega``. In the two rows that ``Phi_1^+`` keeps, the ``omega`` terms cancel exactly
(``(Phi_3 E)_x = -omega E_y`` against ``(Phi_2)_x = omega E_y + ...``; row 3 has none), so (4.5)
is explicit: ``v = v_r cos E_theta + k [R sig(e)^gamma]_x``, ``omega = omega_r + k sig(e_theta)^gamma``.
A test checks this against (4.5) evaluated with ``omega`` inside.

FC has no sliding surface; for the logged "sliding variable" it reports the two outputs it
drives, ``[E_x, E_theta]``.
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.functions import sig
from etsmc.params import STRICT, Positive
from etsmc.reference import REF

L = layout("FC", "k", "gamma")
"""Packed gains of (4.5): ``k`` and ``gamma``."""


@kernel
def fc_world_error(E, ref: np.ndarray):
    """World-frame error ``e = R(theta)^T E`` with ``theta = theta_r - E_theta``."""
    th = ref[REF.theta_r] - E[2]
    c, s = math.cos(th), math.sin(th)
    return c * E[0] - s * E[1], s * E[0] + c * E[1], E[2]


@kernel
def fc_compute(p: np.ndarray, x: np.ndarray, t: float, dt: float, E, ref: np.ndarray, d_hat):
    """Command of the FC, Eqs. (4.5)-(4.6), in the explicit form of the module docstring."""
    k, gam = p[L.k], p[L.gamma]
    e = fc_world_error(E, ref)
    th = ref[REF.theta_r] - E[2]
    v = ref[REF.v_r] * math.cos(E[2]) + k * (math.cos(th) * sig(e[0], gam)
                                             + math.sin(th) * sig(e[1], gam)) - d_hat[0]
    return (v, ref[REF.omega_r] + k * sig(e[2], gam) - d_hat[1]), (E[0], E[2]), x


@kernel
def fc_surface(p: np.ndarray, x: np.ndarray, E, ref: np.ndarray):
    """The outputs FC drives, ``(E_x, E_theta)`` (FC has no sliding surface)."""
    return E[0], E[2]


@register
@dataclass(frozen=True, config=STRICT)
class FCController:
    """Gains of (4.5): ``k = 1``, ``gamma = 0.5`` (Section 4.1)."""

    kind: Literal["fc"] = "fc"
    k: Positive = 1.0
    """Gain ``k`` of (4.5), in 1/s (m^(1-gamma)/s for the position rows)."""
    gamma: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.5
    """Exponent ``gamma`` of (4.5), ``0 < gamma < 1``."""

    name: ClassVar[str] = "fc"
    role: ClassVar[str] = "controller"
    input_matrix: ClassVar[bool] = True
    """It inverts an input matrix: a non-finite command from finite inputs means it is singular."""
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.k, self.gamma])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    surface = staticmethod(fc_surface)
    compute = staticmethod(fc_compute)
