"""The kinematic plant: the unicycle (2.1) with the matched disturbances of (2.4)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.integrators import rk_step
from etsmc.params import STRICT
from etsmc.plant import kinematics


@kernel
def kinematic_step(p: np.ndarray, x: np.ndarray, V, dt: float, a: np.ndarray, b: np.ndarray,
                   dist: np.ndarray, k: int, scratch: np.ndarray) -> None:
    """One step of (2.1) with ``V`` held (:func:`etsmc.integrators.rk_step`), in place."""
    x[0], x[1], x[2] = rk_step((x[0], x[1], x[2]), V, dt, a, b, dist, k, scratch)


@register
@dataclass(frozen=True, config=STRICT)
class KinematicPlant:
    """The article's plant: the robot follows the applied ``(v, omega)`` exactly."""

    kind: Literal["kinematic"] = "kinematic"
    name: ClassVar[str] = "kinematic"
    role: ClassVar[str] = "plant"
    torques: ClassVar[bool] = False
    """Whether it models wheel torques (a free-spinning wheel fault needs that)."""
    state_size: ClassVar[int] = 3
    """The state is the pose ``(x, y, theta)``."""
    state_names: ClassVar[tuple[str, ...]] = ("x", "y", "theta")
    continuous_rate = staticmethod(kinematics)
    """The continuous-time form ``q' = f(q, V, d)`` of (2.1) (python-control's continuous
    system)."""

    def pack(self, ctx: Context) -> np.ndarray:
        """No parameters."""
        return np.zeros(0)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """The pose ``ctx.q0`` (a kinematic robot has no velocity of its own)."""
        return np.array(ctx.q0, dtype=np.float64)

    step = staticmethod(kinematic_step)
