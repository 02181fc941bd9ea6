"""Marker for per-step kernels, compiled by numba when it is available.

A *kernel* is a module-level function that implements one equation of the article on plain
floats and NumPy arrays only: no dataclasses, dicts or other Python objects cross its signature.
The same function serves the reference engine (called from Python) and the compiled engine
(called from compiled code), so the article's math exists exactly once.

Rules for a kernel:

- arguments and return values are floats, ints, bools, ``float64`` arrays or tuples of those;
- it calls only other kernels and functions of :mod:`math` / :mod:`numpy` that numba supports;
- a kernel the engine loop calls allocates no array: a component's state is an array that the
  engine owns and the kernel updates in place (controller ``x``, trigger ``w``), and anything
  else it computes goes into a buffer passed for that purpose (the observers' ``z_next``, the
  integrator's scratch); no other input is ever mutated. The loop, which inlines every
  component kernel, is then compiled without reference counting (see :func:`kernel`). Kernels
  run once per run or outside the loop (the disturbance table, the Monte Carlo batch, the
  observer's continuous-time rate used in analysis) may allocate.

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

REFCOUNT_SWITCH = JIT and hasattr(getattr(numba.core, "options", None), "DefaultOptions") and \
    hasattr(numba.core.options.DefaultOptions, "_nrt")
"""True when numba has its (private) ``_nrt`` option; a numba without it compiles the loops with
reference counting: slower, the same numbers."""


def kernel(fn: F | None = None, *, inline: bool = True, refcount: bool = True):
    """Register ``fn`` as a per-step kernel; compile it lazily when :data:`JIT` is set.

    By default a kernel is inlined into its compiled callers (at numba's IR level: numba does not
    inline across separately compiled functions otherwise). That matters for kernels that take
    arrays: inlined into the engine loop, which is compiled without reference counting
    (``refcount=False``, numba's ``_nrt=False``), their array arguments and views cost nothing,
    whereas each one otherwise costs two atomic count updates (about 40 % of the step time
    before). ``inline=False`` is for the loops themselves (:func:`etsmc.engine.run_loop`, the
    Monte Carlo batch) and for the scalar functions of :mod:`etsmc.functions` (floats and tuples
    only): a call to those costs a few nanoseconds, and not inlining them at each of their dozens
    of call sites cut the engine's compilation from 19 s to 5 s at the same speed. A function
    compiled with ``refcount=False`` must allocate nothing, nor may the kernels it inlines.
    """
    def wrap(f):
        KERNELS.append(f)
        if JIT:
            opts = {"cache": True, "error_model": "numpy",
                    "inline": "always" if inline else "never"}
            if not refcount and REFCOUNT_SWITCH:
                opts["_nrt"] = False
            return numba.njit(**opts)(f)
        return f

    return wrap(fn) if fn is not None else wrap


def template(fn: F | None = None, *, inline: bool = True, refcount: bool = True):
    """Mark a function of the loop that calls the components' kernels through
    :mod:`etsmc.dispatch` (the loop of :mod:`etsmc.engine`, the Monte Carlo batch).

    The function itself stays plain Python: run by Python, it is the Python driver, reaching the
    kernels through the Python dispatch. Its compiled form is generated per registry of components
    (:mod:`etsmc.components.generate`): a module with its source, the dispatch of the registered
    compiled kernels and ``@kernel(inline=..., refcount=...)`` in place of this decorator, compiled
    by numba and cached on disk per registry. The loop is written once and runs both ways.
    """
    def wrap(f):
        f.__etsmc_template__ = {"inline": inline, "refcount": refcount}
        TEMPLATES.append(f)
        return f

    return wrap(fn) if fn is not None else wrap


TEMPLATES: list[Callable] = []
"""Every :func:`template`, in the order their modules define them."""


def python_function(fn: Callable) -> Callable:
    """The plain Python function behind a kernel (itself when not compiled)."""
    return getattr(fn, "py_func", fn)
