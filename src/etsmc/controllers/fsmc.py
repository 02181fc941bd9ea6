"""Finite-time sliding-mode controller (FSMC) of the article's reference [26], Eqs. (4.1)-(4.4).

``xi_1 = [E_x, E_theta + rho / (|E_x| + rho) atan(E_y)]`` (4.2),
``S = xi_1 + k_1 int sign(xi_1) dtau`` (4.1),
``V_c = (HG)^-1 (-k_2 sign(S) - Phi) - delta_hat`` (4.3), ``Phi = H F + k_1 sign(xi_1)``.

**Algebraic loop (article notes, item 11, deviation D11).** ``F`` of (4.4) contains the angular
velocity ``omega`` that (4.3) computes. Writing the error dynamics (2.4) in input-affine form,
``E' = F_0 + G'(E) (V + d)`` with ``F_0 = [v_r cos E_theta, v_r sin E_theta, omega_r]`` and
``G' = [[-1, E_y], [0, -E_x], [0, -1]]``, the loop is solved exactly:
``V = (H G')^-1 (-k_2 sign(S) - H F_0 - k_1 sign(xi_1)) - delta_hat``. This is the unique
``omega`` that satisfies (4.3) with that same ``omega`` inside ``F`` (a test checks the fixed
point). ``det(H G') = 1 + rho E_x / ((|E_x| + rho)(1 + E_y^2)) > 0``: it never vanishes, but tends
to 0 as ``E_x -> -infinity``; below ``det_min`` the controller returns ``nan`` and the engine
stops with status ``"singular"``. ``algebraic_loop = "previous"`` instead uses the previous
command's ``omega`` in ``F`` with the printed ``HG``.

``rho`` is not given in the article; the default 1 m makes the weight ``rho / (|E_x| + rho)``
equal 1/2 at the scale of the article's initial errors (1 m) and 1 at ``E_x = 0``.
The switching function is the literal ``sign`` by default: the article reports FSMC's chattering.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.functions import SWITCHING_CODES, sign, switch
from etsmc.params import STRICT, Positive
from etsmc.reference import REF

SwitchingName = Literal["sign", "boundary_layer", "tanh"]
L = layout("FSMC", "k1", "k2", "rho", "switching", "width", "exact", "det_min")
"""Packed gains of (4.1)-(4.4): ``k_1, k_2, rho``, the switching function's code and width,
``exact`` (1: the algebraic loop solved exactly) and the singularity guard."""
X = layout("FSMCState", "int_1", "int_2", "sign_1", "sign_2", "omega")
"""Its memory: ``int sign(xi_1)`` (2), the last ``sign(xi_1)`` (2), the last ``omega``."""


@kernel
def fsmc_xi(E, rho: float):
    """``xi_1`` of (4.2)."""
    return E[0], E[2] + rho / (abs(E[0]) + rho) * math.atan(E[1])


@kernel
def fsmc_surface(p: np.ndarray, x: np.ndarray, E, ref: np.ndarray):
    """Sliding variable ``S = xi_1 + k_1 int sign(xi_1)``, Eq. (4.1)."""
    xi1, xi2 = fsmc_xi(E, p[L.rho])
    return xi1 + p[L.k1] * x[X.int_1], xi2 + p[L.k1] * x[X.int_2]


@kernel
def fsmc_compute(p: np.ndarray, x: np.ndarray, t: float, dt: float, E, ref: np.ndarray, d_hat):
    """Command of the FSMC, Eqs. (4.1)-(4.4), with the algebraic loop resolved (module doc)."""
    k1, k2, rho, code = p[L.k1], p[L.k2], p[L.rho], int(p[L.switching])
    width, exact, det_min = p[L.width], p[L.exact], p[L.det_min]
    Ex, Ey, Et = E[0], E[1], E[2]
    vr, wr = ref[REF.v_r], ref[REF.omega_r]
    i1 = x[X.int_1] + dt * x[X.sign_1]  # int sign(xi_1): the value held over the last interval
    i2 = x[X.int_2] + dt * x[X.sign_2]
    xi1, xi2 = fsmc_xi(E, rho)
    S1, S2 = xi1 + k1 * i1, xi2 + k1 * i2
    den = abs(Ex) + rho
    h21 = -rho * sign(Ex) * math.atan(Ey) / (den * den)  # (4.4)
    h22 = rho / (den * (1.0 + Ey * Ey))
    f0x, f0y = vr * math.cos(Et), vr * math.sin(Et)
    sg1, sg2 = switch(xi1, code, width), switch(xi2, code, width)
    r1 = -k2 * switch(S1, code, width) - k1 * sg1
    r2 = -k2 * switch(S2, code, width) - k1 * sg2
    if exact > 0.5:
        # H F_0 and H G' (module docstring); rows of (4.3) solved for [v, omega].
        r1 -= f0x
        r2 -= h21 * f0x + h22 * f0y + wr
        a11, a12, a21, a22 = -1.0, Ey, -h21, h21 * Ey - h22 * Ex - 1.0
    else:
        w_prev = x[X.omega]
        fx, fy = w_prev * Ey + f0x, -w_prev * Ex + f0y
        r1 -= fx
        r2 -= h21 * fx + h22 * fy + wr
        a11, a12, a21, a22 = -1.0, 0.0, -h21, -1.0  # HG of (4.4)
    det = a11 * a22 - a12 * a21
    if abs(det) < det_min:
        v, w = np.nan, np.nan
    else:
        v = (a22 * r1 - a12 * r2) / det - d_hat[0]
        w = (-a21 * r1 + a11 * r2) / det - d_hat[1]
    x[X.int_1], x[X.int_2], x[X.sign_1], x[X.sign_2], x[X.omega] = i1, i2, sg1, sg2, w
    return (v, w), (S1, S2), x


@register
@dataclass(frozen=True, config=STRICT)
class FSMCController:
    """Gains of (4.1)-(4.4): ``k_1 = k_2 = 1`` (Section 4.1); ``rho`` not in the article."""

    kind: Literal["fsmc"] = "fsmc"
    k1: Positive = 1.0
    """Integral gain ``k_1`` of (4.1)."""
    k2: Positive = 1.0
    """Switching gain ``k_2`` of (4.3)."""
    rho: Positive = 1.0
    """``rho`` of (4.2), m (not in the article)."""
    switching: SwitchingName = "sign"
    """Switching function for every ``sign`` of (4.1)-(4.4) (``sign(S)`` and ``sign(xi_1)``); the
    literal ``sign`` by default."""
    switching_width: Positive = 0.05
    """Width of the continuous switching functions."""
    algebraic_loop: Literal["exact", "previous"] = "exact"
    """Resolution of ``omega`` inside ``F`` (module docstring, deviation D11)."""
    det_min: Positive = 1e-9
    """Guard: ``|det(HG)|`` below this is treated as singular."""

    name: ClassVar[str] = "fsmc"
    role: ClassVar[str] = "controller"
    input_matrix: ClassVar[bool] = True
    """It inverts an input matrix: a non-finite command from finite inputs means it is singular."""
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.k1, self.k2, self.rho, float(SWITCHING_CODES[self.switching]),
                         self.switching_width, 1.0 if self.algebraic_loop == "exact" else 0.0,
                         self.det_min])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`X`: all zero but the last ``omega``, ``omega_r(0)``."""
        return np.array([0.0, 0.0, 0.0, 0.0, ctx.ref0[REF.omega_r]])

    surface = staticmethod(fsmc_surface)
    compute = staticmethod(fsmc_compute)
