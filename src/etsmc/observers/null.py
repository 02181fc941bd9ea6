"""The null observer: no disturbance compensation (``d_hat = 0``)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.conditions import CheckContext, Estimation, Row, fmt
from etsmc.params import STRICT


@kernel
def null_estimate(p: np.ndarray, z: np.ndarray, t: float, E, ref: np.ndarray, dt: float,
                  out: np.ndarray):
    """``d_hat = 0``; no gains (``nan``); no state."""
    return (0.0, 0.0), (np.nan, np.nan)


@kernel
def null_commit(p: np.ndarray, z_next: np.ndarray, V, dt: float) -> np.ndarray:
    """No state."""
    return z_next


@register
@dataclass(frozen=True, config=STRICT)
class NullObserver:
    """Estimate zero; lets the engine run a controller without compensation and without an ``if``."""

    kind: Literal["none"] = "none"
    name: ClassVar[str] = "none"
    role: ClassVar[str] = "observer"

    def pack(self, ctx: Context) -> np.ndarray:
        """No parameters."""
        return np.zeros(0)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    def estimation(self, ctx: CheckContext) -> Estimation:
        """Without an observer the estimation error is ``Delta`` itself (Remark 3): ``Gamma =
        gamma = Delta_bar`` (shape (2,)), for the controller's and the trigger's rows."""
        gamma = ctx.delta_bar.copy()
        return Estimation({"-": (gamma, gamma)})

    def conditions(self, ctx: CheckContext) -> list[Row]:
        """Remark 3's row: the estimation error is ``Delta``, bounded by ``Delta_bar``."""
        gamma = ctx.estimation.default[1]
        return [Row("theorem1.none", "No observer: estimation error = Delta", "Remark 3", "-",
                    f"gamma = Delta_bar = ({fmt(gamma[0])}, {fmt(gamma[1])})", None,
                    values={"gamma": gamma})]

    estimate = staticmethod(null_estimate)
    commit = staticmethod(null_commit)
