"""Fixed-step explicit Runge-Kutta integrators for the plant (2.1), methods as data.

Each method is its Butcher tableau; one kernel, :func:`rk_step`, advances the pose over one step
with the command held constant (zero-order hold) and the disturbance ``d(t)`` taken at each
stage time. The article does not name its solver (article notes, item 10): forward Euler and the
classic RK4 are offered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsmc._kernel import kernel
from etsmc.plant import kinematics


@dataclass(frozen=True)
class Tableau:
    """Butcher tableau of an explicit method: ``a`` (s, s) strictly lower, ``b`` (s,), ``c`` (s,)."""

    name: str
    order: int
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray


EULER = Tableau("euler", 1, np.zeros((1, 1)), np.array([1.0]), np.array([0.0]))
RK4 = Tableau("rk4", 4,
              np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0],
                        [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]),
              np.array([1.0, 2.0, 2.0, 1.0]) / 6.0,
              np.array([0.0, 0.5, 0.5, 1.0]))
INTEGRATORS = {m.name: m for m in (EULER, RK4)}


@kernel
def rk_step(q, V, dt: float, a: np.ndarray, b: np.ndarray, d: np.ndarray, step: int,
            k: np.ndarray) -> tuple[float, float, float]:
    """Pose ``(x, y, theta)`` after one step of the explicit RK method ``(a, b)``, ``V`` held.

    Stage ``i`` starts from ``q + dt sum_j a[i, j] k_j`` with the disturbance
    ``(d[0, step, i], d[1, step, i])``, its value at the stage time ``t_step + c[i] dt`` sampled
    beforehand by :func:`etsmc.signals.sample_stages`, and the step adds ``dt sum_i b[i] k_i``.
    ``k`` (shape ``(stages, 3)``) is scratch space for the stage derivatives, overwritten; the
    engine allocates it once per run instead of once per step.
    """
    s = b.shape[0]
    ox, oy, oth = q[0], q[1], q[2]
    for i in range(s):
        xi, yi, thi = q[0], q[1], q[2]
        for j in range(i):
            aij = dt * a[i, j]
            xi += aij * k[j, 0]
            yi += aij * k[j, 1]
            thi += aij * k[j, 2]
        k0, k1, k2 = kinematics((xi, yi, thi), V, (d[0, step, i], d[1, step, i]))
        k[i, 0], k[i, 1], k[i, 2] = k0, k1, k2
        ox += dt * b[i] * k0
        oy += dt * b[i] * k1
        oth += dt * b[i] * k2
    return ox, oy, oth
