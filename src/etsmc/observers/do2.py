"""Do2: fixed-time disturbance observer.

The article cites it ([19]) without writing it out (article notes, item 11). We use the fixed-time
observer of J. Zhou, K. Guo, X. Yu, L. Guo, L. Xie, "Fixed-time observer based safety control
for a quadrotor UAV", IEEE Trans. Aerosp. Electron. Syst. 57 (2021), on the channels of
:mod:`etsmc.observers.channels`:

``z_1' = -k_1 (sig(e)^a + sig(e)^b) + f_0 + z_2 + M V``,
``z_2' = -k_2 (sig(e)^(2a-1) + sig(e)^(2b-1))``, ``e = z_1 - x``, ``0.5 < a < 1 < b < 1.5``,

``d_hat = M^-1 z_2``. Gains chosen here (the article gives none): ``a = 0.8``, ``b = 1.2`` (midway in
their allowed ranges); ``k_1 = 10``, ``k_2 = 50``. For ``a = b = 1`` the error obeys
``e'' + 2 k_1 e' + 2 k_2 e = -Delta'``: these gains make it critically damped with natural
frequency 10 rad/s, ten times the fastest disturbance frequency of (4.7), and ``omega_n dt = 0.1``
keeps forward Euler at 0.01 s well inside its stability region (checked in the tests by the
settling of the estimate on a constant disturbance). State ``z = [z_1 (2), z_2 (2), E_y]``
(5 entries: ``E_y`` of the step, the entry of ``M``, is kept for the input term ``M V``),
``z_1(0) = x(0)``, ``z_2(0) = 0``, ``E_y(0)``; forward Euler at the step.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.functions import sig
from etsmc.observers.channels import Z, channel_commit, channel_drift, channel_error, channel_state
from etsmc.params import STRICT, Positive
from etsmc.surface import apply_b_inverse

L = layout("Do2", "k1", "k2", "a", "b")
"""Packed gains and exponents of the fixed-time observer."""


@kernel
def do2_estimate(p: np.ndarray, z: np.ndarray, t: float, E, ref: np.ndarray, dt: float,
                   out: np.ndarray):
    """``d_hat = M(E)^-1 z_2`` (no adaptive gains: ``nan``) and the forward-Euler step (into ``out``) of the
    fixed-time observer without its ``M V`` term (``E_y``, the entry of ``M``, in ``z[4]``)."""
    k1, k2, a, b = p[L.k1], p[L.k2], p[L.a], p[L.b]
    e = channel_error(z, E)
    f0 = channel_drift(E, ref)
    for i, (j1, j2) in enumerate(((Z.z1_x, Z.z2_x), (Z.z1_theta, Z.z2_theta))):
        out[j1] = z[j1] + dt * (f0[i] + z[j2] - k1 * (sig(e[i], a) + sig(e[i], b)))
        out[j2] = z[j2] - dt * k2 * (sig(e[i], 2 * a - 1) + sig(e[i], 2 * b - 1))
    out[Z.e_y] = E[1]
    return apply_b_inverse((z[Z.z2_x], z[Z.z2_theta]), E[1]), (np.nan, np.nan)


@register
@dataclass(frozen=True, config=STRICT)
class Do2Observer:
    """Fixed-time observer gains (not in the article; see the module docstring)."""

    kind: Literal["do2"] = "do2"
    k1: Positive = 10.0
    """Gain of the first layer (1/s for a = b = 1)."""
    k2: Positive = 50.0
    """Gain of the second layer (1/s^2 for a = b = 1)."""
    a: Annotated[float, Field(gt=0.5, lt=1.0)] = 0.8
    """Exponent ``0.5 < a < 1``."""
    b: Annotated[float, Field(gt=1.0, lt=1.5)] = 1.2
    """Exponent ``1 < b < 1.5``."""

    name: ClassVar[str] = "do2"
    role: ClassVar[str] = "observer"
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.k1, self.k2, self.a, self.b])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`etsmc.observers.channels.Z`."""
        return channel_state(ctx)

    estimate = staticmethod(do2_estimate)
    commit = staticmethod(channel_commit)
