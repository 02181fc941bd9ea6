"""Fixed-step explicit Runge-Kutta integrators for the plant (2.1), methods as data.

Each method is its Butcher tableau; one kernel, :func:`rk_step`, advances the pose over one step
with the command held constant (zero-order hold) and the disturbance ``d(t)`` evaluated at each
stage time. The article does not name its solver (NOTES item 10): forward Euler and the classic
RK4 are offered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsmc._kernel import kernel
from etsmc.plant import kinematics
from etsmc.signals import disturbance_value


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
def rk_step(q, V, t: float, dt: float, a: np.ndarray, b: np.ndarray, c: np.ndarray,
            d_off: np.ndarray, d_amp: np.ndarray, d_freq: np.ndarray,
            d_phase: np.ndarray) -> tuple[float, float, float]:
    """Pose ``(x, y, theta)`` after one step of the explicit RK method ``(a, b, c)``, ``V`` held.

    Stage ``i`` starts from ``q + dt sum_j a[i, j] k_j`` with the disturbance at ``t + c[i] dt``
    (evaluated once per distinct stage time), and the step adds ``dt sum_i b[i] k_i``.
    """
    return rk_step_d0(q, V, t, dt, a, b, c, d_off, d_amp, d_freq, d_phase,
                      disturbance_value(t, d_off, d_amp, d_freq, d_phase),
                      np.empty((b.shape[0], 3)))


@kernel
def rk_step_d0(q, V, t: float, dt: float, a: np.ndarray, b: np.ndarray, c: np.ndarray,
               d_off: np.ndarray, d_amp: np.ndarray, d_freq: np.ndarray, d_phase: np.ndarray,
               d0, k: np.ndarray) -> tuple[float, float, float]:
    """:func:`rk_step` given the disturbance ``d0 = d(t)`` already evaluated (``c[0] = 0``).

    ``k`` (shape ``(stages, 3)``) is scratch space for the stage derivatives, overwritten; the
    engine allocates it once per run instead of once per step.
    """
    s = b.shape[0]
    ox, oy, oth = q[0], q[1], q[2]
    d = d0
    for i in range(s):
        xi, yi, thi = q[0], q[1], q[2]
        for j in range(i):
            aij = dt * a[i, j]
            xi += aij * k[j, 0]
            yi += aij * k[j, 1]
            thi += aij * k[j, 2]
        if i > 0 and c[i] != c[i - 1]:
            d = disturbance_value(t + c[i] * dt, d_off, d_amp, d_freq, d_phase)
        k0, k1, k2 = kinematics((xi, yi, thi), V, d)
        k[i, 0], k[i, 1], k[i, 2] = k0, k1, k2
        ox += dt * b[i] * k0
        oy += dt * b[i] * k1
        oth += dt * b[i] * k2
    return ox, oy, oth
