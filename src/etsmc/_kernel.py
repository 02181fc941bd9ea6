"""Marker for per-step kernels, compiled by numba when it is available.

A *kernel* is a module-level function that implements one equation of the article on plain
floats and NumPy arrays only: no dataclasses, dicts or other Python objects cross its signature.
The same function serves the reference engine (called from Python) and the compiled engine
(called from compiled code), so the article's math exists exactly once.

Rules for a kernel:

- arguments and return values are floats, ints, bools, ``float64`` arrays or tuples of those;
- it calls only other kernels and functions of :mod:`math` / :mod:`numpy` that numba supports;
- it never mutates its inputs: a new state is returned, or written into an output buffer that
  the caller passes for that purpose (the observers' ``z_next``, the integrator's scratch).

With numba installed, ``@kernel`` returns ``numba.njit(cache=True)(fn)`` (compiled lazily on
first call, cached on disk); the plain Python function stays available as ``.py_func``. Setting
the environment variable ``ETSMC_JIT=0`` (or numba's own ``NUMBA_DISABLE_JIT=1``) keeps every
kernel pure Python, for debugging and for the pure-Python reference runs of the test suite.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

KERNELS: list[Callable] = []

try:  # pragma: no cover - exercised by the environment, not by a branch test
    import numba
except ImportError:  # pragma: no cover
    numba = None

JIT = numba is not None and os.environ.get("ETSMC_JIT", "1") != "0" and \
    os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0")
"""True when kernels are compiled."""


def kernel(fn: F | None = None, *, inline: bool = True):
    """Register ``fn`` as a per-step kernel; compile it lazily when :data:`JIT` is set.

    Kernels are inlined into their compiled callers (numba does not inline across separately
    compiled functions otherwise, and the call overhead of the many small kernels dominated the
    step time). ``inline=False`` is for loops that receive other kernels as arguments
    (:func:`etsmc.engine.run_loop`), which numba cannot inline.
    """
    def wrap(f):
        KERNELS.append(f)
        if JIT:
            return numba.njit(cache=True, error_model="numpy",
                              inline="always" if inline else "never")(f)
        return f

    return wrap(fn) if fn is not None else wrap


def python_function(fn: Callable) -> Callable:
    """The plain Python function behind a kernel (itself when not compiled)."""
    return getattr(fn, "py_func", fn)
