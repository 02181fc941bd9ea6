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
from etsmc.signals import signal_value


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
def rk_step(q: np.ndarray, V: np.ndarray, t: float, dt: float, a: np.ndarray, b: np.ndarray,
            c: np.ndarray, d_off: np.ndarray, d_amp: np.ndarray, d_freq: np.ndarray,
            d_phase: np.ndarray) -> np.ndarray:
    """Pose after one step of the explicit RK method ``(a, b, c)`` with ``V`` held; shape ``(3,)``."""
    s = b.shape[0]
    k = np.zeros((s, 3))
    for i in range(s):
        qi = q.copy()
        for j in range(i):
            qi += dt * a[i, j] * k[j]
        d = signal_value(t + c[i] * dt, d_off, d_amp, d_freq, d_phase)
        k[i] = kinematics(qi, V, d)
    out = q.copy()
    for i in range(s):
        out += dt * b[i] * k[i]
    return out
