"""Differential-drive robot: kinematics (2.1), posture error (2.2) and error dynamics (2.4).

Small vectors are tuples of floats: ``q = (x, y, theta)``, ``V = (v, omega)``, ``d = (d_1, d_2)``,
``E = (E_x, E_y, E_theta)`` (no allocation in compiled code).
"""

from __future__ import annotations

import math

from etsmc._kernel import kernel
from etsmc.functions import wrap_angle

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


@kernel
def kinematics(q: Vec3, V: Vec2, d: Vec2) -> Vec3:
    """Pose rate ``q' = S(theta) (V + d)``, Eq. (2.1) with the matched disturbances of (2.4).

    ``q`` pose ``(x, y, theta)`` (m, m, rad); ``V`` command ``(v, omega)`` (m/s, rad/s);
    ``d`` disturbances ``(d_1, d_2)`` on the linear and angular velocity channels.
    """
    v = V[0] + d[0]
    return v * math.cos(q[2]), v * math.sin(q[2]), V[1] + d[1]


@kernel
def posture_error(q: Vec3, qr) -> Vec3:
    """Body-frame posture error ``E = R(theta) (q_r - q)``, Eq. (2.2).

    ``qr`` is any indexable ``(x_r, y_r, theta_r, ...)`` (a reference row). The heading error
    ``E_theta`` is wrapped to ``(-pi, pi]`` (deviation D4; Assumption 2 asks ``|E_theta| <= pi``).
    """
    c, s = math.cos(q[2]), math.sin(q[2])
    dx, dy = qr[0] - q[0], qr[1] - q[1]
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(qr[2] - q[2])


@kernel
def error_dynamics(E: Vec3, V: Vec2, d: Vec2, vr: float, wr: float) -> Vec3:
    """Disturbed posture-error dynamics ``E'``, Eq. (2.4) (Eq. (2.3) when ``d = 0``)."""
    w = V[1] + d[1]
    return (w * E[1] - (V[0] + d[0]) + vr * math.cos(E[2]), -w * E[0] + vr * math.sin(E[2]),
            wr - w)
