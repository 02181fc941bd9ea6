"""Do1: finite-time (super-twisting) sliding-mode disturbance observer.

The article cites it ([23], "finite-time disturbance observer", with chattering) without writing
it out (article notes, item 11). We use the standard second-order sliding-mode (super-twisting)
observer of A. Levant, "Higher-order sliding modes, differentiation and output-feedback
control", Int. J. Control 76 (2003) 924-941, on the channels of :mod:`etsmc.observers.channels`:

``z_1' = f_0 + M V + z_2 - lambda_1 sig(e)^(1/2)``, ``z_2' = -lambda_2 sign(e)``, ``e = z_1 - x``,

with ``z_2 -> Delta = M d`` in finite time when ``|Delta'| <= L``, and ``d_hat = M^-1 z_2``. Its last
layer integrates ``sign(e)``, so under a fixed step the estimate carries a saw-tooth of amplitude
about ``lambda_2 dt``: the chattering the article reports. Gains: Levant's recommended
``lambda_1 = 1.5 sqrt(L)``, ``lambda_2 = 1.1 L`` with ``L = 2`` (the disturbances (4.7), (4.8)
have ``|d'| <= 0.35``; the factor covers the ``E_y d_2`` coupling in ``Delta``).
State ``z = [z_1 (2), z_2 (2), E_y]`` (``E_y`` kept for the input term), ``z_1(0) = x(0)``,
``z_2(0) = 0``; forward Euler at the step.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.functions import sig, sign
from etsmc.observers.channels import Z, channel_commit, channel_drift, channel_error, channel_state
from etsmc.params import STRICT, Positive
from etsmc.surface import apply_b_inverse

L = layout("Do1", "lam1", "lam2")
"""Packed gains: ``lambda_1`` of the ``sig(e)^(1/2)`` term, ``lambda_2`` of the ``sign`` layer."""


@kernel
def do1_estimate(p: np.ndarray, z: np.ndarray, t: float, E, ref: np.ndarray, dt: float,
                   out: np.ndarray):
    """``d_hat = M(E)^-1 z_2`` (no adaptive gains: ``nan``) and the forward-Euler step (into ``out``) of the
    super-twisting observer without its ``M V`` term (``E_y``, the entry of ``M``, in ``z[4]``)."""
    lam1, lam2 = p[L.lam1], p[L.lam2]
    e = channel_error(z, E)
    f0 = channel_drift(E, ref)
    for i, (k1, k2) in enumerate(((Z.z1_x, Z.z2_x), (Z.z1_theta, Z.z2_theta))):
        out[k1] = z[k1] + dt * (f0[i] + z[k2] - lam1 * sig(e[i], 0.5))
        out[k2] = z[k2] - dt * lam2 * sign(e[i])
    out[Z.e_y] = E[1]
    return apply_b_inverse((z[Z.z2_x], z[Z.z2_theta]), E[1]), (np.nan, np.nan)


@register
@dataclass(frozen=True, config=STRICT)
class Do1Observer:
    """Super-twisting observer gains, ``lambda_1 = 1.5 sqrt(L)``, ``lambda_2 = 1.1 L``, ``L = 2``."""

    kind: Literal["do1"] = "do1"
    lam1: Positive = 1.5 * math.sqrt(2.0)
    """Gain of the ``sig(e)^(1/2)`` term."""
    lam2: Positive = 2.2
    """Gain of the ``sign(e)`` layer, 1/s^2 (must exceed the bound ``L`` of ``|Delta'|``)."""

    name: ClassVar[str] = "do1"
    role: ClassVar[str] = "observer"
    layout: ClassVar = L
    renamed: ClassVar = {"lambda1": "lam1", "lambda2": "lam2"}
    """Older names, accepted with a warning until the next release (:mod:`etsmc.config`)."""

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.lam1, self.lam2])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`etsmc.observers.channels.Z`."""
        return channel_state(ctx)

    estimate = staticmethod(do1_estimate)
    commit = staticmethod(channel_commit)
