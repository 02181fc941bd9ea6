"""Reference trajectory: a unicycle driven by ``v_r(t)``, ``omega_r(t)`` from ``q_r(0)``.

Section 4: ``x_r' = v_r cos(theta_r)``, ``y_r' = v_r sin(theta_r)``, ``theta_r' = omega_r``; the
article's circle has ``v_r = 0.7`` m/s, ``omega_r = 0.6`` rad/s, ``q_r(0) = 0``.

The reference is sampled once on the simulation grid before the loop runs. Constant velocities
use the closed-form arc; other profiles are integrated by scipy's ``DOP853`` at ``rtol = atol =
1e-12``, so the reference never inherits the fixed-step integrator's error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsmc.components.contract import layout
from etsmc.signals import Signal

REF_COLUMNS = ("x_r", "y_r", "theta_r", "v_r", "omega_r", "v_r_dot", "omega_r_dot")
"""Columns of the sampled reference array; shape ``(N, 7)``."""
REF = layout("Ref", *REF_COLUMNS)
"""Offsets of a reference row by name (``ref[REF.omega_r]``), for kernels."""


@dataclass(frozen=True)
class Reference:
    """Unicycle reference with initial pose ``q0`` and one-channel velocity signals."""

    q0: np.ndarray
    v: Signal
    omega: Signal

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference on the grid ``t``: array ``(len(t), 7)`` with columns :data:`REF_COLUMNS`."""
        out = np.empty((len(t), 7))
        out[:, 3] = self.v.values(t)[:, 0]
        out[:, 4] = self.omega.values(t)[:, 0]
        out[:, 5] = self.v.rates(t)[:, 0]
        out[:, 6] = self.omega.rates(t)[:, 0]
        if len(t) == 1 and t[0] == 0.0:
            out[:, :3] = self.q0
        elif self.v.is_constant and self.omega.is_constant:
            out[:, :3] = _arc(self.q0, float(out[0, 3]), float(out[0, 4]), t)
        else:
            from scipy.integrate import solve_ivp  # scipy on first use

            def rhs(tt, q):
                vr = self.v.value(tt)[0]
                return [vr * np.cos(q[2]), vr * np.sin(q[2]), self.omega.value(tt)[0]]

            if t[0] == 0.0 and np.all(np.diff(t) > 0.0):  # the simulation grid
                sol = solve_ivp(rhs, (t[0], t[-1]), self.q0, method="DOP853", t_eval=t,
                                rtol=1e-12, atol=1e-12)
                out[:, :3] = sol.y.T
            else:  # any other times: q0 still holds at t = 0
                out[:, :3] = self._integrated(rhs, t)
        return out

    def _integrated(self, rhs, t: np.ndarray) -> np.ndarray:
        """Pose at arbitrary times ``t`` (any order, either sign), integrated from ``q0`` at 0."""
        from scipy.integrate import solve_ivp

        out = np.empty((len(t), 3))
        for side in (t >= 0.0, t < 0.0):
            if not side.any():
                continue
            tu, inv = np.unique(t[side], return_inverse=True)
            end = float(tu[-1] if tu[0] >= 0.0 else tu[0])
            order = tu if end >= 0.0 else tu[::-1]
            if end == 0.0:
                out[side] = self.q0
                continue
            sol = solve_ivp(rhs, (0.0, end), self.q0, method="DOP853", t_eval=order,
                            rtol=1e-12, atol=1e-12)
            y = sol.y.T if end >= 0.0 else sol.y.T[::-1]
            out[side] = y[inv]
        return out


def _arc(q0: np.ndarray, v: float, w: float, t: np.ndarray) -> np.ndarray:
    """Closed-form unicycle pose for constant ``v``, ``w``; shape ``(len(t), 3)``."""
    x0, y0, th0 = q0
    th = th0 + w * t
    if abs(w) < 1e-12:
        return np.column_stack([x0 + v * t * np.cos(th0), y0 + v * t * np.sin(th0), th])
    return np.column_stack([x0 + v / w * (np.sin(th) - np.sin(th0)),
                            y0 - v / w * (np.cos(th) - np.cos(th0)), th])
