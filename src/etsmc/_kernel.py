"""Marker for per-step kernels.

A *kernel* is a module-level function that implements one equation of the article on plain
floats and NumPy arrays only: no dataclasses, dicts or other Python objects cross its signature.
The reference engine calls kernels directly from Python; a compiled engine compiles the very same
functions, so the article's math exists exactly once.

Rules for a kernel:

- arguments and return values are floats, ints, bools, 1-D ``float64`` arrays or tuples of those;
- it calls only other kernels and functions of :mod:`math` / :mod:`numpy` that have a compiled
  counterpart;
- it never mutates its inputs: a new state is returned, never written in place.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

KERNELS: list[Callable] = []


def kernel(fn: F) -> F:
    """Register ``fn`` as a per-step kernel and return it unchanged."""
    KERNELS.append(fn)
    return fn
