"""Kanayama et al.'s tracking controller, the classic differential-drive baseline.

Y. Kanayama, Y. Kimura, F. Miyazaki and T. Noguchi, "A stable tracking control method for an
autonomous mobile robot", Proc. IEEE ICRA 1990, pp. 384-389, Eq. (6):

``v = v_r cos(E_theta) + K_x E_x``,
``omega = omega_r + v_r (K_y E_y + K_theta sin(E_theta))``,

on the error ``E = (E_x, E_y, E_theta) = R(theta) (q_r - q)`` of (2.2), which is the paper's
``p_e``. The paper shows the origin asymptotically stable for ``v_r > 0`` and positive gains
(a Lyapunov function ``(E_x^2 + E_y^2) / 2 + (1 - cos E_theta) / K_y``), and critical damping of
the linearised ``E_y`` and ``E_theta`` loop at ``K_y = K_theta^2 / 4``; the defaults are the
paper's (``K_x = 10 /s``, ``K_y = 64 /m^2``, ``K_theta = 16 /m``). It is not in the article; the
paper has no disturbance observer: with one (``[observer]``), its estimate is subtracted from the
command as for the article's controllers (``V - d_hat``), and with ``kind = "none"`` it is the
paper's law. It has no sliding surface; for the logged "sliding variable" it reports
``(E_x, E_theta)``.

This file is the whole controller: its record, its layout, its kernels and its registration.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.params import STRICT, Positive
from etsmc.reference import REF

L = layout("Kanayama", "k_x", "k_y", "k_theta")
"""Packed gains of Kanayama et al.'s Eq. (6)."""


@kernel
def kanayama_compute(p: np.ndarray, x: np.ndarray, t: float, dt: float, E, ref: np.ndarray,
                     d_hat):
    """Command of Kanayama et al. (1990), Eq. (6) (module docstring), less ``d_hat``."""
    vr, wr = ref[REF.v_r], ref[REF.omega_r]
    v = vr * math.cos(E[2]) + p[L.k_x] * E[0]
    w = wr + vr * (p[L.k_y] * E[1] + p[L.k_theta] * math.sin(E[2]))
    return (v - d_hat[0], w - d_hat[1]), (E[0], E[2]), x


@kernel
def kanayama_surface(p: np.ndarray, x: np.ndarray, E, ref: np.ndarray):
    """The outputs it drives, ``(E_x, E_theta)`` (no sliding surface)."""
    return E[0], E[2]


@register
@dataclass(frozen=True, config=STRICT)
class KanayamaController:
    """Gains of Kanayama et al. (1990), Eq. (6); defaults from the paper."""

    kind: Literal["kanayama"] = "kanayama"
    k_x: Positive = 10.0
    """Gain ``K_x`` of ``E_x``, 1/s."""
    k_y: Positive = 64.0
    """Gain ``K_y`` of ``E_y``, 1/m^2."""
    k_theta: Positive = 16.0
    """Gain ``K_theta`` of ``sin(E_theta)``, 1/m (``K_y = K_theta^2 / 4``: critical damping)."""

    name: ClassVar[str] = "kanayama"
    role: ClassVar[str] = "controller"
    layout: ClassVar = L
    baseline: ClassVar[bool] = True
    """A baseline of the comparisons: it joins Experiment 1's ablation with every observer."""

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.k_x, self.k_y, self.k_theta], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    surface = staticmethod(kanayama_surface)
    compute = staticmethod(kanayama_compute)
