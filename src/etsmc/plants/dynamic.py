"""A dynamic differential-drive robot: mass, inertia and wheel motors with a velocity loop, so
that the applied ``(v, omega)`` are set-points the robot reaches with lag.

The model is the standard reduced Lagrangian model of a differential-drive robot with its centre
of mass on the wheel axle (R. Fierro and F. L. Lewis, "Control of a nonholonomic mobile robot:
backstepping kinematics into dynamics", J. Robotic Systems 14(3), 1997; R. Dhaouadi and A. A.
Hatab, "Dynamic modelling of differential-drive mobile robots using Lagrange and Newton-Euler
methodologies: a unified framework", Adv. Robot. Autom. 2(2), 2013):

``m_e v' = (tau_R + tau_L) / r - c_v v``, ``I_e omega' = L (tau_R - tau_L) / (2 r) - c_omega omega``,

with ``m_e = m + 2 I_w / r^2`` and ``I_e = I + I_w L^2 / (2 r^2)`` (wheel inertia ``I_w`` about
its axle), and each wheel's motor torque from a proportional velocity loop on its set-point,
``tau_j = sat(K (w_j* - w_j), tau_max)``, ``w_R = (v + omega L / 2) / r``. The pose follows
(2.1) with the body velocities and the matched disturbances of (2.4):
``x' = (v + d_1) cos theta``, ``y' = (v + d_1) sin theta``, ``theta' = omega + d_2``.
A ``free`` wheel fault (``[actuator]``) sets that wheel's torque to zero from its start time.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.params import STRICT, NonNegative, Positive

# Packed parameters: the names of the offsets
P_M, P_I, P_R, P_L, P_K, P_TAU, P_CV, P_CW, P_FREE_R, P_FREE_L = range(10)
STATE = 5  # (x, y, theta, v, omega)


@kernel
def _sat(x: float, lim: float) -> float:
    return -lim if x < -lim else (lim if x > lim else x)


@kernel
def dynamic_rate(p: np.ndarray, t: float, s, V, d):
    """Time derivative of the state ``s = (x, y, theta, v, omega)`` (module docstring)."""
    r, L = p[P_R], p[P_L]
    v, om = s[3], s[4]
    half = om * L / 2.0
    # tau_j = sat(K (w_j* - w_j)), wheel speeds w_j = rim speed / r
    tau_r = _sat(p[P_K] * ((V[0] + V[1] * L / 2.0) - (v + half)) / r, p[P_TAU])
    tau_l = _sat(p[P_K] * ((V[0] - V[1] * L / 2.0) - (v - half)) / r, p[P_TAU])
    if t >= p[P_FREE_R]:
        tau_r = 0.0
    if t >= p[P_FREE_L]:
        tau_l = 0.0
    dv = ((tau_r + tau_l) / r - p[P_CV] * v) / p[P_M]
    dw = (L * (tau_r - tau_l) / (2.0 * r) - p[P_CW] * om) / p[P_I]
    vt = v + d[0]
    return vt * math.cos(s[2]), vt * math.sin(s[2]), om + d[1], dv, dw


@kernel
def dynamic_step(p: np.ndarray, x: np.ndarray, V, dt: float, a: np.ndarray, b: np.ndarray,
                 dist: np.ndarray, k: int, scratch: np.ndarray) -> None:
    """One explicit Runge-Kutta step ``(a, b)`` of :func:`dynamic_rate` with ``V`` held, in place
    (``scratch`` of shape ``(stages, >= 5)`` holds the stage derivatives; the stage times are
    ``t_k + c_i dt`` with ``c_i = sum_j a_ij``, as for every explicit method)."""
    for i in range(b.shape[0]):
        ci = 0.0
        s0, s1, s2, s3, s4 = x[0], x[1], x[2], x[3], x[4]
        for j in range(i):
            h = dt * a[i, j]
            ci += a[i, j]
            s0 += h * scratch[j, 0]
            s1 += h * scratch[j, 1]
            s2 += h * scratch[j, 2]
            s3 += h * scratch[j, 3]
            s4 += h * scratch[j, 4]
        rate = dynamic_rate(p, (k + ci) * dt, (s0, s1, s2, s3, s4), V,
                            (dist[0, k, i], dist[1, k, i]))
        for m in range(STATE):
            scratch[i, m] = rate[m]
    for m in range(STATE):
        acc = x[m]
        for i in range(b.shape[0]):
            acc += dt * b[i] * scratch[i, m]
        x[m] = acc


@register
@dataclass(frozen=True, config=STRICT)
class DynamicPlant:
    """Mass, inertia and velocity-controlled wheel motors (module docstring); defaults: a small
    robot with the geometry of the shipped MuJoCo model."""

    kind: Literal["dynamic"] = "dynamic"
    mass: Positive = 3.0
    """Mass ``m`` of the robot, kg."""
    inertia: Positive = 0.05
    """Yaw inertia ``I`` about the axle centre, kg m^2."""
    wheel_inertia: NonNegative = 1e-4
    """Inertia ``I_w`` of each wheel about its axle, kg m^2."""
    wheel_radius: Positive = 0.05
    """Wheel radius ``r``, m."""
    track_width: Positive = 0.3
    """Distance ``L`` between the wheels, m."""
    motor_gain: Positive = 0.4
    """Velocity-loop gain ``K``, N m s/rad (torque per wheel-speed error). The loops' time
    constants are ``m_e r^2 / (2 K)`` for ``v`` and ``2 I_e r^2 / (K L^2)`` for ``omega`` (0.0096 s
    and 0.0072 s with the defaults): an explicit step must not be much longer (RK4 is stable up
    to about 2.8 times the time constant, Euler up to 2 times)."""
    torque_max: Positive = 2.0
    """Largest motor torque ``tau_max``, N m."""
    damping_v: NonNegative = 0.0
    """Linear damping ``c_v``, N s/m."""
    damping_omega: NonNegative = 0.0
    """Angular damping ``c_omega``, N m s."""
    name: ClassVar[str] = "dynamic"
    role: ClassVar[str] = "plant"
    torques: ClassVar[bool] = True
    """Whether it models wheel torques (a free-spinning wheel fault needs that)."""
    state_size: ClassVar[int] = STATE
    state_names: ClassVar[tuple[str, ...]] = ("x", "y", "theta", "v_body", "omega_body")
    """The state is ``(x, y, theta, v, omega)``: the pose, then the body velocity."""

    def pack(self, ctx: Context) -> np.ndarray:
        """``[m_e, I_e, r, L, K, tau_max, c_v, c_omega, free_R, free_L]`` (offsets ``P_*``): the
        start times of the actuator's free-wheel faults last (``inf``: none)."""
        act = getattr(ctx.scenario, "actuator", None)
        free_wheels = act.free_wheels() if hasattr(act, "free_wheels") else (math.inf, math.inf)
        r, L, iw = self.wheel_radius, self.track_width, self.wheel_inertia
        m_e = self.mass + 2.0 * iw / r**2
        i_e = self.inertia + iw * L**2 / (2.0 * r**2)
        return np.array([m_e, i_e, r, L, self.motor_gain, self.torque_max, self.damping_v,
                         self.damping_omega, *free_wheels], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """The pose ``ctx.q0`` moving with the body velocity ``ctx.velocity0 = (v, omega)`` (at
        rest by default)."""
        return np.array([*ctx.q0, *ctx.velocity0], dtype=np.float64)

    step = staticmethod(dynamic_step)
