"""The two measured error channels used by the baseline observers Do1 and Do2.

Rows ``E_x`` and ``E_theta`` of (2.4) form a fully actuated system in ``x = [E_x, E_theta]``:

``x' = f_0(E) + M(E) (V + d)``, ``f_0 = [v_r cos E_theta, omega_r]``, ``M = [[-1, E_y], [0, -1]]``

(``det M = 1``). An observer of this system estimates the lumped term ``Delta = M d`` and returns
``d_hat = M^-1 Delta_hat``. ``M`` is the matrix ``B`` of (3.3) with ``b = E_y``.
"""

from __future__ import annotations

import math

import numpy as np

from etsmc._kernel import kernel
from etsmc.functions import wrap_angle
from etsmc.surface import apply_b


@kernel
def channel_drift(E, ref: np.ndarray) -> tuple[float, float]:
    """``f_0(E) = (v_r cos E_theta, omega_r)``."""
    return ref[3] * math.cos(E[2]), ref[4]


@kernel
def channel_error(z: np.ndarray, E) -> tuple[float, float]:
    """Observer error ``z_1 - x`` with ``x = (E_x, E_theta)``, heading component wrapped."""
    return z[0] - E[0], wrap_angle(z[1] - E[2])


@kernel
def channel_commit(p: np.ndarray, z_next: np.ndarray, V, dt: float) -> np.ndarray:
    """Observer contract's ``commit`` for Do1 and Do2: add ``dt M(E) V`` to the prepared
    ``z_1``; ``z_next[4]`` holds the ``E_y`` of ``M`` at the estimate."""
    mv = apply_b(V, z_next[4])
    z_next[0] += dt * mv[0]
    z_next[1] += dt * mv[1]
    return z_next
