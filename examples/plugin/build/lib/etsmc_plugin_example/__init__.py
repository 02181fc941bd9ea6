"""An etsmc plug-in: a Lyapunov-based tracking controller written in plain Python.

``pip install examples/plugin`` and etsmc finds the kind ``"lyapunov"`` through the entry point
of this package's ``pyproject.toml``: ``etsmc run``, ``check``, ``montecarlo``, ``tune`` and
``etsmc.Tracker`` all run it, and its scenario ships beside it (``scenario.toml``).

The law (a Lyapunov design of the Jiang-Nijmeijer type, on the error (2.2) of etsmc's article):

``v = v_r cos(E_theta) + k_1 E_x``,
``omega = omega_r + k_2 v_r E_y sinc(E_theta) + k_3 E_theta``, ``sinc(a) = sin(a) / a``,

which makes ``W = (E_x^2 + E_y^2) / 2 + E_theta^2 / (2 k_2)`` decrease for positive gains and
``v_r > 0``; the disturbance estimate of etsmc's observer is subtracted from the command. Its
kernels are plain Python (``compiled = False``): etsmc runs them in its Python driver (slower than
its compiled loop, and it says so once). A module of a plug-in imports ``etsmc.components`` and
what its kernels need, not ``etsmc.config`` (which reads the registry as it loads).
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.params import STRICT, Positive
from etsmc.reference import REF

L = layout("Lyapunov", "k1", "k2", "k3")
"""Named offsets of the packed gains."""


def _sinc(a: float) -> float:
    return 1.0 - a * a / 6.0 if abs(a) < 1e-4 else math.sin(a) / a


def lyapunov_compute(p, x, t, dt, E, ref, d_hat):
    """The command (module docstring), less the disturbance estimate."""
    vr, wr = ref[REF.v_r], ref[REF.omega_r]
    v = vr * math.cos(E[2]) + p[L.k1] * E[0]
    w = wr + p[L.k2] * vr * E[1] * _sinc(E[2]) + p[L.k3] * E[2]
    return (v - d_hat[0], w - d_hat[1]), (E[0], E[2]), x


def lyapunov_surface(p, x, E, ref):
    """No sliding surface: the outputs it drives, ``(E_x, E_theta)``."""
    return E[0], E[2]


@register
@dataclass(frozen=True, config=STRICT)
class LyapunovController:
    """Gains of the law (module docstring)."""

    kind: Literal["lyapunov"] = "lyapunov"
    k1: Positive = 2.0
    """Gain of ``E_x``, 1/s."""
    k2: Positive = 10.0
    """Gain of ``E_y``, 1/m^2."""
    k3: Positive = 3.0
    """Gain of ``E_theta``, 1/s."""

    name: ClassVar[str] = "lyapunov"
    role: ClassVar[str] = "controller"
    layout: ClassVar = L
    compiled: ClassVar[bool] = False

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.array([self.k1, self.k2, self.k3], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """No memory."""
        return np.zeros(0)

    compute = staticmethod(lyapunov_compute)
    surface = staticmethod(lyapunov_surface)
