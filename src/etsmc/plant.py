"""Differential-drive robot: kinematics (2.1), posture error (2.2) and error dynamics (2.4)."""

from __future__ import annotations

import math

import numpy as np

from etsmc._kernel import kernel
from etsmc.functions import wrap_angle


@kernel
def kinematics(q: np.ndarray, V: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Pose rate ``q' = S(theta) (V + d)``, Eq. (2.1) with the matched disturbances of (2.4).

    Parameters
    ----------
    q : (3,) array
        Pose ``[x, y, theta]`` (m, m, rad).
    V : (2,) array
        Command ``[v, omega]`` (m/s, rad/s).
    d : (2,) array
        Disturbances ``[d_1, d_2]`` on the linear and angular velocity channels.
    """
    v = V[0] + d[0]
    w = V[1] + d[1]
    out = np.empty(3)
    out[0] = v * math.cos(q[2])
    out[1] = v * math.sin(q[2])
    out[2] = w
    return out


@kernel
def posture_error(q: np.ndarray, qr: np.ndarray) -> np.ndarray:
    """Body-frame posture error ``E = R(theta) (q_r - q)``, Eq. (2.2).

    The heading error ``E_theta`` is wrapped to ``(-pi, pi]`` (the article leaves it unwrapped;
    Assumption 2 asks ``|E_theta| <= pi``).
    """
    c, s = math.cos(q[2]), math.sin(q[2])
    dx, dy = qr[0] - q[0], qr[1] - q[1]
    E = np.empty(3)
    E[0] = c * dx + s * dy
    E[1] = -s * dx + c * dy
    E[2] = wrap_angle(qr[2] - q[2])
    return E


@kernel
def error_dynamics(E: np.ndarray, V: np.ndarray, d: np.ndarray, vr: float, wr: float) -> np.ndarray:
    """Disturbed posture-error dynamics ``E'``, Eq. (2.4) (Eq. (2.3) when ``d = 0``)."""
    w = V[1] + d[1]
    out = np.empty(3)
    out[0] = w * E[1] - (V[0] + d[0]) + vr * math.cos(E[2])
    out[1] = -w * E[0] + vr * math.sin(E[2])
    out[2] = wr - w
    return out
