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
from etsmc.components.contract import Context, layout
from etsmc.functions import wrap_angle
from etsmc.reference import REF
from etsmc.surface import apply_b

Z = layout("ChannelState", "z1_x", "z1_theta", "z2_x", "z2_theta", "e_y")
"""The memory of Do1 and Do2: the first layer ``z_1`` (an estimate of ``x = (E_x, E_theta)``),
the second ``z_2`` (of ``Delta``), and the ``E_y`` of ``M`` at the last estimate (for ``commit``)."""


@kernel
def channel_drift(E, ref: np.ndarray) -> tuple[float, float]:
    """``f_0(E) = (v_r cos E_theta, omega_r)``."""
    return ref[REF.v_r] * math.cos(E[2]), ref[REF.omega_r]


@kernel
def channel_error(z: np.ndarray, E) -> tuple[float, float]:
    """Observer error ``z_1 - x`` with ``x = (E_x, E_theta)``, heading component wrapped."""
    return z[Z.z1_x] - E[0], wrap_angle(z[Z.z1_theta] - E[2])


@kernel
def channel_commit(p: np.ndarray, z_next: np.ndarray, V, dt: float) -> np.ndarray:
    """Observer contract's ``commit`` for Do1 and Do2: add ``dt M(E) V`` to the prepared
    ``z_1``; ``z_next[Z.e_y]`` holds the ``E_y`` of ``M`` at the estimate."""
    mv = apply_b(V, z_next[Z.e_y])
    z_next[Z.z1_x] += dt * mv[0]
    z_next[Z.z1_theta] += dt * mv[1]
    return z_next


def channel_state(ctx: Context) -> np.ndarray:
    """The memory at ``t = 0`` (layout :data:`Z`): ``z_1`` at the measured ``(E_x, E_theta)``,
    ``z_2 = 0``."""
    E0 = ctx.E0
    return np.array([E0[0], E0[2], 0.0, 0.0, E0[1]], dtype=np.float64)
