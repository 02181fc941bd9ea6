"""Event-triggered SMC of Nath et al. [33], *reconstructed* (article notes, item 11, deviation D15).

The article gives no equations for it, only its parameter names and, in Remark 10, the
determinant of its input matrix, ``Delta = lambda + v_r x_e / (1 + y_e^2)``. The article says
[33] designs its controller by dynamic feedback linearisation; this reconstruction is not that:
it is a kinematic sliding-mode controller on the error kinematics (2.4), with ``V = (v, omega)``
as the input and no added controller state. Reconstruction:

- sliding surface ``sigma = [x_e, lambda theta_e + v_r atan(y_e)]`` (it yields exactly that
  determinant), with ``(x_e, y_e, theta_e) = E`` of (2.2);
- from (2.4) without disturbance, ``sigma' = F + G V`` with
  ``F = [v_r cos theta_e, lambda omega_r + v_r' atan(y_e) + v_r^2 sin(theta_e) / (1 + y_e^2)]`` and
  ``G = [[-1, y_e], [0, -(lambda + v_r x_e / (1 + y_e^2))]]``, ``det G = Delta``;
- reaching law ``sigma' = -diag(c_1, c_2) sigma - d_m sign(sigma)``, i.e.
  ``V = G^-1 (-F - diag(c_1, c_2) sigma - d_m sign(sigma))``, evaluated on the sampled error at
  each event (triggering rule: :mod:`etsmc.triggers.nath`); no disturbance observer (``d_m``
  bounds the disturbance).

Parameters from Experiment 2: ``lambda = 1``, ``c_1 = c_2 = 1``, ``d_m = 1``; ``rho``, ``varpi``,
``c_3`` belong to the trigger; ``v_m = w_m = 1`` are not needed by this reconstruction. Near
``Delta = 0`` the command grows as ``1 / Delta`` (the high-gain problem of Remark 10); below
``det_min`` the controller returns ``nan`` and the engine stops with status ``"singular"``.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.controllers.proposed import SwitchingName
from etsmc.functions import SWITCHING_CODES, switch
from etsmc.params import STRICT, Positive
from etsmc.reference import REF

L = layout("Nath", "lam", "c1", "c2", "d_m", "switching", "width", "det_min")
"""Packed gains of the reconstruction: ``lambda, c_1, c_2, d_m``, the switching function's code
and width, the singularity guard."""


@kernel
def nath_sigma(p: np.ndarray, E, ref: np.ndarray):
    """Reconstructed surface ``sigma = (x_e, lambda theta_e + v_r atan(y_e))``."""
    return E[0], p[L.lam] * E[2] + ref[REF.v_r] * math.atan(E[1])


@kernel
def nath_surface(p: np.ndarray, x: np.ndarray, E, ref: np.ndarray):
    """Sliding variable of the reconstruction."""
    return nath_sigma(p, E, ref)


@kernel
def nath_compute(p: np.ndarray, x: np.ndarray, t: float, dt: float, E, ref: np.ndarray, d_hat):
    """Reconstructed command ``V = G^-1 (-F - C sigma - d_m sign(sigma))`` (module docstring)."""
    lam, c1, c2, dm = p[L.lam], p[L.c1], p[L.c2], p[L.d_m]
    code, width, det_min = int(p[L.switching]), p[L.width], p[L.det_min]
    xe, ye, te = E[0], E[1], E[2]
    vr, wr, dvr = ref[REF.v_r], ref[REF.omega_r], ref[REF.v_r_dot]
    s1, s2 = nath_sigma(p, E, ref)
    q = 1.0 + ye * ye
    f1 = vr * math.cos(te)
    f2 = lam * wr + dvr * math.atan(ye) + vr * vr * math.sin(te) / q
    g22 = -(lam + vr * xe / q)
    if abs(g22) < det_min:
        return (np.nan, np.nan), (s1, s2), x
    r1 = -f1 - c1 * s1 - dm * switch(s1, code, width)
    r2 = -f2 - c2 * s2 - dm * switch(s2, code, width)
    w = r2 / g22
    v = -r1 + ye * w
    return (v - d_hat[0], w - d_hat[1]), (s1, s2), x


@register
@dataclass(frozen=True, config=STRICT)
class NathController:
    """Reconstructed Nath et al. ETSMC gains; defaults from Experiment 2's parameter list."""

    kind: Literal["nath"] = "nath"
    lam: Positive = 1.0
    """``lambda`` of the surface (Experiment 2: 1)."""
    c1: Positive = 1.0
    """Reaching gain of ``sigma_1`` (Experiment 2: ``c_1 = 1``)."""
    c2: Positive = 1.0
    """Reaching gain of ``sigma_2`` (Experiment 2: ``c_2 = 1``)."""
    d_m: Positive = 1.0
    """Switching gain, the disturbance bound (Experiment 2: ``d_m = 1``)."""
    switching: SwitchingName = "sign"
    """Switching function (the literal ``sign`` by default; it is held between events)."""
    switching_width: Positive = 0.05
    det_min: Positive = 1e-9
    """Guard on ``|Delta|``."""

    name: ClassVar[str] = "nath"
    role: ClassVar[str] = "controller"
    input_matrix: ClassVar[bool] = True
    """It inverts an input matrix: a non-finite command from finite inputs means it is singular."""
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.lam, self.c1, self.c2, self.d_m,
                         float(SWITCHING_CODES[self.switching]), self.switching_width,
                         self.det_min])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    surface = staticmethod(nath_surface)
    compute = staticmethod(nath_compute)
