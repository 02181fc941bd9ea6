"""The observer contract.

An observer estimates the matched disturbance ``d = [d_1, d_2]`` of (2.4). It holds only its
parameters; its memory is an explicit state vector ``z`` (1-D ``float64``) that the engine passes
in and gets back. Implementers provide:

``pack(surface) -> p``
    The parameters as one 1-D ``float64`` array; ``surface`` is the scenario's
    :class:`etsmc.surface.SurfaceParams`, for components built on the surface (3.1).
``initial_state(surface, E0, ref0) -> z0``
    The state at ``t = 0`` from the first measurement ``E0`` (shape ``(3,)``) and reference row
    ``ref0`` (shape ``(7,)``).
``estimate(p, z, t, E, ref) -> (d_hat, r)``  (kernel, static)
    The estimate ``d_hat`` (shape ``(2,)``) available at time ``t`` and the observer's switching
    gains ``r`` (shape ``(2,)``; ``nan`` for observers without adaptive gains).
``advance(p, z, t, E, ref, V, dt) -> z_new``  (kernel, static)
    The state one step later, given the command ``V`` held over ``[t, t + dt)``.

The engine calls ``estimate`` before the controller (so the controller can compensate with
``d_hat``) and ``advance`` after it. Observers run on the robot side at every step, whatever the
trigger decides.
"""

from __future__ import annotations

from typing import ClassVar, Protocol

import numpy as np


class Observer(Protocol):
    """Structural interface of every observer (see module docstring)."""

    name: ClassVar[str]

    def pack(self, surface) -> np.ndarray: ...

    def initial_state(self, surface, E0: np.ndarray, ref0: np.ndarray) -> np.ndarray: ...

    @staticmethod
    def estimate(p: np.ndarray, z: np.ndarray, t: float, E: np.ndarray,
                 ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    @staticmethod
    def advance(p: np.ndarray, z: np.ndarray, t: float, E: np.ndarray, ref: np.ndarray,
                V: np.ndarray, dt: float) -> np.ndarray: ...
