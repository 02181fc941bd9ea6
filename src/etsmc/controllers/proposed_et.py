"""The proposed event-triggered sliding-mode controller, Eq. (3.42).

``V_c = -B^-1(E_k) (J(E_k) H(E_k) + beta_k sign(s_k) + theta_k + k s_k + P(E_k)) - d_k``,
``theta_k = k_s^2 s_k / (k_s ||s_k|| + exp(-lambda_s t_k))``, ``beta_k = diag(|E_x_k| + beta_3, beta_2)``,

where the subscript ``k`` marks the values sent at the event ``t_k``. This is (3.29) evaluated
on sampled values with an error-dependent ``beta_1``: it uses the very same kernel,
:func:`etsmc.controllers.proposed.proposed_compute`; the engine calls it only at events and holds
its command in between. Defaults are Experiment 2's gains (``beta_2 = 2``, ``beta_3 = 3``) and
Table 1's ``k``, ``k_s``, ``lambda_s``. Whether gains satisfy (3.45) is reported by
:func:`etsmc.theory.et_gain_bounds`.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.conditions import CheckContext, Command, EventGains, Row
from etsmc.controllers.proposed import (
    L,
    SwitchingName,
    pack_proposed,
    proposed_compute,
    proposed_surface,
)
from etsmc.params import STRICT, Positive


@register
@dataclass(frozen=True, config=STRICT)
class ProposedETController:
    """Gains of (3.42); defaults from Experiment 2 and Table 1."""

    kind: Literal["proposed_et"] = "proposed_et"
    beta2: Positive = 2.0
    """``beta_2`` of (3.42) (Experiment 2: 2)."""
    beta3: Positive = 3.0
    """``beta_3`` in ``beta_1 = |E_x| + beta_3`` (Experiment 2: 3)."""
    k: Positive = 1.0
    """Linear gain ``k``, 1/s (Table 1)."""
    k_s: Positive = 2.0
    """Gain ``k_s`` (Table 1)."""
    lam_s: Annotated[float, Field(ge=0.0)] = 0.05
    """Decay rate ``lambda_s`` of the ``exp(-lambda_s t_k)`` term, 1/s (Table 1)."""
    switching: SwitchingName = "boundary_layer"
    """Switching function replacing ``sign(s_k)`` (deviation D2)."""
    switching_width: Positive = 0.05
    """Boundary-layer width."""

    name: ClassVar[str] = "proposed_et"
    role: ClassVar[str] = "controller"
    input_matrix: ClassVar[bool] = True
    """It inverts an input matrix: a non-finite command from finite inputs means it is singular."""
    layout: ClassVar = L
    renamed: ClassVar = {"lambda_s": "lam_s"}
    """Older names, accepted with a warning until the next release (:mod:`etsmc.config`)."""

    def pack(self, ctx: Context) -> np.ndarray:
        """Same layout as :class:`~etsmc.controllers.proposed.ProposedController`, ``ex_gain = 1``."""
        return pack_proposed(ctx, (self.beta3, self.beta2), self.k, self.k_s, self.lam_s,
                             self.switching, self.switching_width, 1.0)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    def switching_gains(self, x_m: float = 0.0) -> np.ndarray:
        """``(beta_1, beta_2)`` of (3.42) at ``|E_x_k| = x_m``, shape (2,): ``beta_1 = x_m +
        beta_3``, the smallest at ``x_m = 0``, the largest at the bound of ``|E_x_k|``."""
        return np.array([self.beta3 + x_m, self.beta2])

    def conditions(self, ctx: CheckContext) -> list[Row]:
        """Remark 8 and Theorem 3 at the smallest ``beta_1 = beta_3``
        (:func:`etsmc.controllers.proposed_conditions.conditions`)."""
        from etsmc.controllers import proposed_conditions

        return proposed_conditions.conditions(
            self, ctx, " (beta_1 = |E_x_k| + beta_3 >= beta_3)")

    def loop_conditions(self, ctx: CheckContext) -> list[Row]:
        """Its held command (:func:`etsmc.controllers.proposed_conditions.loop_conditions`)."""
        from etsmc.controllers import proposed_conditions

        return proposed_conditions.loop_conditions(self, ctx)

    def command(self, ctx: CheckContext) -> Command:
        """The bound of its command, for (3.49), and its gains, for Theorem 4's (3.45)
        (:func:`etsmc.controllers.proposed_conditions.command`)."""
        from etsmc.controllers import proposed_conditions

        return proposed_conditions.command(self, ctx, EventGains(self.beta2, self.beta3,
                                                                 self.k_s))

    surface = staticmethod(proposed_surface)
    compute = staticmethod(proposed_compute)
