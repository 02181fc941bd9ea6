"""The controller contract.

A controller maps a measurement to a command ``V = [v, omega]``. It holds only its gains; any
memory (integrators, filters) is an explicit state vector ``x`` (1-D ``float64``, possibly empty)
that the engine owns and ``compute`` updates in place (no kernel allocates, see
:mod:`etsmc._kernel`). Implementers provide:

``pack(surface) -> p``
    The gains as one 1-D ``float64`` array; ``surface`` is the scenario's
    :class:`etsmc.surface.SurfaceParams`.
``initial_state(surface, E0, ref0) -> x0``
    The controller state at ``t = 0``.
``surface(p, x, E, ref) -> s``  (kernel, static)
    The controller's sliding variable (2-tuple) at the current measurement, for logging.
``compute(p, x, t, dt, E, ref, d_hat) -> (V, s, x)``  (kernel, static)
    The command ``V`` (2-tuple), the sliding variable ``s`` at the sampled measurement (2-tuple,
    the value :func:`surface` would give, so that the engine need not compute it twice) and the
    state ``x``, updated in place to its new value, from the time ``t`` (the sampling instant
    ``t_k`` under event triggering), the error ``E`` (3 values), the reference row ``ref``
    (7 values, :data:`etsmc.reference.REF_COLUMNS`; a tuple in the engine) and the disturbance
    estimate ``d_hat`` (2 values).
    ``dt`` is the time since the previous call (0 at the first call, the engine step under
    every-step triggering); a controller with an integrator advances it over that interval with
    the value it held (forward Euler). A controller whose input matrix is singular returns a
    non-finite command; the engine then stops with status ``"singular"``.
"""

from __future__ import annotations

from typing import ClassVar, Protocol

import numpy as np


class Controller(Protocol):
    """Structural interface of every controller (see module docstring)."""

    name: ClassVar[str]

    def pack(self, surface) -> np.ndarray: ...

    def initial_state(self, surface, E0: np.ndarray, ref0: np.ndarray) -> np.ndarray: ...

    @staticmethod
    def surface(p: np.ndarray, x: np.ndarray, E: np.ndarray, ref: np.ndarray) -> np.ndarray: ...

    @staticmethod
    def compute(p: np.ndarray, x: np.ndarray, t: float, dt: float, E: np.ndarray, ref: np.ndarray,
                d_hat) -> tuple: ...
