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
``estimate(p, z, t, E, ref, dt, z_next) -> (d_hat, r)``  (kernel, static)
    The estimate ``d_hat`` (2-tuple) available at time ``t`` from the error ``E`` (3-tuple) and
    the reference row ``ref``, and the observer's switching gains ``r`` (2-tuple; ``nan`` for
    observers without adaptive gains). It writes into the output buffer ``z_next`` (same shape
    as ``z``, never ``z`` itself) the state one step of ``dt`` later, except for the term of its
    dynamics that is linear in the command; what that term needs is stored in ``z_next`` too.
    ``z`` is not modified.
``commit(p, z_next, V, dt) -> z_next``  (kernel, static)
    Completes ``z_next`` in place with the command's term, for the command ``V`` held over
    ``[t, t + dt)``.

The engine owns two state buffers and swaps them each step, so no state array is allocated per
step. The split lets the engine call ``estimate`` before the controller (which compensates with
``d_hat``) without computing the observer's terms twice: every observer here models the
input-affine plant, so its rate is ``f(z, E) + G(E) V``. Observers run on the robot side at
every step, whatever the trigger decides.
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
    def estimate(p: np.ndarray, z: np.ndarray, t: float, E, ref: np.ndarray, dt: float,
                 z_next: np.ndarray) -> tuple: ...

    @staticmethod
    def commit(p: np.ndarray, z_next: np.ndarray, V, dt: float) -> np.ndarray: ...
