"""The proposed observer-based finite-time sliding-mode controller, Eq. (3.29).

``V_c = -B^-1(E) (J H + beta sw(s) + k s + P + k_s^2 s / (k_s ||s|| + exp(-lambda_s t))) - d_hat``

with ``sw`` the switching function: the article's literal ``sign`` or a continuous boundary layer
(article notes, item 5, deviation D2 in ``docs/reproduction.md``).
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
from etsmc.conditions import CheckContext, Command, Row
from etsmc.functions import SWITCHING_CODES, switch
from etsmc.params import STRICT, Positive
from etsmc.reference import REF
from etsmc.surface import SURFACE, apply_b_inverse, sliding_variable, surface_terms

L = layout("Proposed", SURFACE, "beta_1", "beta_2", "k", "k_s", "lam_s", "switching", "width",
           "ex_gain")
"""Packed gains of (3.29) / (3.42): the surface first (:data:`etsmc.surface.SURFACE`), then
``beta_1, beta_2, k, k_s, lam_s``, the switching function's code and width, and ``ex_gain``
(1 for (3.42)'s ``beta_1 = |E_x| + beta_3``, 0 for (3.29))."""

SwitchingName = Literal["sign", "boundary_layer", "tanh"]


@kernel
def proposed_compute(p: np.ndarray, x: np.ndarray, t: float, dt: float, E, ref: np.ndarray,
                     d_hat):
    """Command of the finite-time SMC, Eq. (3.29), on the surface (3.1).

    Under event triggering the engine calls it at the events only, with the sent ``E``, ``d_hat``
    and ``t = t_k``: it is then the event-triggered law (3.42) (with ``beta_1 = |E_x| + beta_3``
    when ``ex_gain = 1``, see :class:`etsmc.controllers.proposed_et.ProposedETController`).
    """
    k, ks, lam_s = p[L.k], p[L.k_s], p[L.lam_s]
    code, width = int(p[L.switching]), p[L.width]
    s1, s2, b, g1, g2 = surface_terms(E, ref, p)  # the surface heads p
    smooth = ks * ks / (ks * math.sqrt(s1 * s1 + s2 * s2) + math.exp(-lam_s * t))
    beta1 = p[L.beta_1] + p[L.ex_gain] * abs(E[0])  # (3.42): beta_1 = |E_x| + beta_3
    u1 = g1 + beta1 * switch(s1, code, width) + k * s1 + smooth * s1
    u2 = g2 + p[L.beta_2] * switch(s2, code, width) + k * s2 + smooth * s2
    v1, v2 = apply_b_inverse((u1, u2), b)
    return (-v1 - d_hat[0], -v2 - d_hat[1]), (s1, s2), x


@kernel
def proposed_surface(p: np.ndarray, x: np.ndarray, E, ref: np.ndarray):
    """Sliding variable of the proposed controller, Eq. (3.1)."""
    return sliding_variable(E, ref[REF.omega_r], p)


def pack_proposed(ctx: Context, beta, k, k_s, lam_s, switching, width,
                  ex_gain) -> np.ndarray:
    """Packed gains of :func:`proposed_compute` (layout :data:`L`)."""
    return np.concatenate([ctx.surface.pack(), beta, [k, k_s, lam_s,
                                                      float(SWITCHING_CODES[switching]), width,
                                                      ex_gain]])


@register
@dataclass(frozen=True, config=STRICT)
class ProposedController:
    """Gains of (3.29); defaults from Table 1 ("Controller").

    ``switching`` / ``switching_width`` are not in the article (deviation D2): ``"sign"`` is the
    literal (3.29); ``"boundary_layer"`` uses ``clip(s / width, -1, 1)``; ``"tanh"`` uses
    ``tanh(s / width)``.
    """

    kind: Literal["proposed"] = "proposed"
    beta1: Positive = 3.0
    """Switching gain ``beta_1`` of ``beta = diag{beta_1, beta_2}`` in (3.29) (``beta_1 > Gamma_1``;
    Table 1: 3)."""
    beta2: Positive = 3.0
    """Switching gain ``beta_2`` of (3.29) (``beta_2 > Gamma_2``; Table 1: 3)."""
    k: Positive = 1.0
    """Linear gain ``k`` of (3.29), 1/s."""
    k_s: Positive = 2.0
    """Gain ``k_s`` of (3.29)."""
    lam_s: Annotated[float, Field(ge=0.0)] = 0.05
    """Decay rate ``lambda_s`` of (3.29), 1/s."""
    switching: SwitchingName = "boundary_layer"
    """Switching function replacing ``sign`` (deviation D2)."""
    switching_width: Positive = 0.05
    """Boundary-layer width of the continuous switching functions (units of ``s``)."""

    name: ClassVar[str] = "proposed"
    role: ClassVar[str] = "controller"
    input_matrix: ClassVar[bool] = True
    """It inverts an input matrix: a non-finite command from finite inputs means it is singular."""
    layout: ClassVar = L
    renamed: ClassVar = {"beta": ("beta1", "beta2"), "lambda_s": "lam_s"}
    """Older names, accepted with a warning until the next release (:mod:`etsmc.config`)."""

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`, ``ex_gain = 0``."""
        return pack_proposed(ctx, (self.beta1, self.beta2), self.k, self.k_s, self.lam_s,
                             self.switching, self.switching_width, 0.0)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    def switching_gains(self, x_m: float = 0.0) -> np.ndarray:
        """``(beta_1, beta_2)`` of (3.29), shape (2,), whatever the bound ``x_m`` of ``|E_x|``."""
        return np.array([self.beta1, self.beta2])

    def conditions(self, ctx: CheckContext) -> list[Row]:
        """Remark 8 and Theorem 3 (:func:`etsmc.controllers.proposed_conditions.conditions`)."""
        from etsmc.controllers import proposed_conditions

        return proposed_conditions.conditions(self, ctx)

    def loop_conditions(self, ctx: CheckContext) -> list[Row]:
        """Its held command (:func:`etsmc.controllers.proposed_conditions.loop_conditions`)."""
        from etsmc.controllers import proposed_conditions

        return proposed_conditions.loop_conditions(self, ctx)

    def command(self, ctx: CheckContext) -> Command:
        """The bound of its command, for (3.49)
        (:func:`etsmc.controllers.proposed_conditions.command`)."""
        from etsmc.controllers import proposed_conditions

        return proposed_conditions.command(self, ctx)

    surface = staticmethod(proposed_surface)
    compute = staticmethod(proposed_compute)
