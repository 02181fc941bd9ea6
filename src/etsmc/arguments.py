"""The one argument checker of the Python APIs: shape, dtype, finiteness and range, each refusal
one line naming the argument the caller passed.

Used by :class:`etsmc.online.Tracker` (``step``, ``restore``, ``restore_vector``,
``from_components``), :func:`etsmc.simulate`, the Gymnasium environment and the python-control
systems of :mod:`etsmc.interop`, and by the result-folder loader
(:func:`etsmc.result.load_result`, whose names are ``file: array 'q'``).

Every check returns the checked value in plain form (a ``float``, an ``int``, a tuple of floats,
a ``float64``/``bool`` array) or raises :class:`ArgumentError`, a :class:`ValueError` whose message
is one of

- ``NAME: expected WHAT, got VALUE`` (an argument: ``dt: expected a finite number > 0, got nan``);
- ``NAME: KEY must be WHAT, got VALUE`` (an entry of an argument:
  ``state: k must be an integer in [0, 2**53], got -1``).

Booleans are not numbers here (``True`` where a time goes is refused), as in the scenario files
(:data:`etsmc.params.STRICT`); NaN is never a valid number, infinity only where a check says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

MAX_COUNT = 2**53
"""Largest step count a state may hold: the largest integer a ``float64`` state vector holds
exactly (:meth:`etsmc.online.Tracker.state_vector`)."""
_REAL = "fiu"
"""NumPy dtype kinds of real numbers (float, signed and unsigned integers)."""


class ArgumentError(ValueError):
    """A Python argument out of its type, shape or range (one line naming it)."""


def show(value: Any, limit: int = 60, plain: bool = False) -> str:
    """``value`` as a short, one-line text, with its type where that is the problem (a boolean
    or a string where a number goes) unless ``plain``."""
    if isinstance(value, (bool, np.bool_)):
        return f"{bool(value)}" + ("" if plain else " (a boolean)")
    if isinstance(value, str):
        text = repr(value) + ("" if plain else " (a string)")
    elif isinstance(value, np.ndarray):
        text = (f"an array of shape {value.shape} and dtype {value.dtype}" if value.size > 8
                else f"array({value.tolist()!r}, dtype={value.dtype})")
    elif value is None or isinstance(value, (int, float, np.number)):
        text = repr(value.item() if isinstance(value, np.number) else value)
    elif isinstance(value, dict):
        text = "a dict" if len(value) > 4 else repr(value)
    elif isinstance(value, (list, tuple)):
        text = repr(value)
    else:
        text = f"a {type(value).__name__}"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def fail(name: str, what: str, got: Any, key: str | None = None, shown: str | None = None
         ) -> NoReturn:
    """Raise the one-line :class:`ArgumentError` of the module docstring."""
    shown = show(got) if shown is None else shown
    if key is None:
        raise ArgumentError(f"{name}: expected {what}, got {shown}")
    raise ArgumentError(f"{name}: {key} must be {what}, got {shown}")


def _bounds(gt, ge, lt, le) -> str:
    lo = f"> {gt:g}" if gt is not None else f">= {ge:g}" if ge is not None else ""
    hi = f"< {lt:g}" if lt is not None else f"<= {le:g}" if le is not None else ""
    if lo and hi:
        return (f"in {'(' if gt is not None else '['}{gt if gt is not None else ge:g}, "
                f"{lt if lt is not None else le:g}{')' if lt is not None else ']'}")
    return lo or hi


def _is_real_scalar(x: Any) -> bool:
    if isinstance(x, (bool, np.bool_)):
        return False
    if isinstance(x, (int, float, np.integer, np.floating)):
        return True
    return isinstance(x, np.ndarray) and x.ndim == 0 and x.dtype.kind in _REAL


def number(x: Any, name: str, *, key: str | None = None, gt: float | None = None,
           ge: float | None = None, lt: float | None = None, le: float | None = None,
           allow_inf: bool = False, unit: str = "") -> float:
    """``x`` as a ``float``: a real number (not a boolean, not a string), never NaN, infinite
    only with ``allow_inf``, within the bounds given (``gt``: ``x > gt``, ``ge``: ``x >= ge``,
    ...)."""
    # the messages are built only on a refusal: this runs once per Tracker.step
    if type(x) is float or type(x) is int or _is_real_scalar(x):
        v = float(x)
        if not (v != v or (not allow_inf and (v == math.inf or v == -math.inf))
                or (gt is not None and not v > gt) or (ge is not None and not v >= ge)
                or (lt is not None and not v < lt) or (le is not None and not v <= le)):
            return v
        x = v
    rng = _bounds(gt, ge, lt, le)
    fail(name, ("a number" if allow_inf else "a finite number") + (f" {rng}" if rng else "")
         + (f" ({unit})" if unit else ""), x, key)


def integer(x: Any, name: str, *, key: str | None = None, ge: int | None = 0,
            le: int | None = MAX_COUNT) -> int:
    """``x`` as an ``int``: an integer (a float with an integral value too, as JSON and state
    vectors hold counts; not a boolean), within ``[ge, le]``."""
    lo = "" if ge is None else f"{ge}"
    hi = "" if le is None else ("2**53" if le == MAX_COUNT else f"{le}")
    what = "an integer" + (f" in [{lo}, {hi}]" if lo and hi else f" >= {lo}" if lo else
                           f" <= {hi}" if hi else "")
    if not _is_real_scalar(x):
        fail(name, what, x, key)
    v = float(x) if not isinstance(x, (int, np.integer)) else None
    if v is not None and not (math.isfinite(v) and v.is_integer()):
        fail(name, what, x, key)
    n = int(x)
    if (ge is not None and n < ge) or (le is not None and n > le):
        fail(name, what, n, key)
    return n


def flag(x: Any, name: str, *, key: str | None = None) -> bool:
    """``x`` as a ``bool``: ``True`` or ``False`` (NumPy's too), nothing else."""
    if not isinstance(x, (bool, np.bool_)):
        fail(name, "True or False", x, key)
    return bool(x)


def choice(x: Any, name: str, allowed: Sequence, *, key: str | None = None):
    """``x`` if it is one of ``allowed`` (compared with ``==``, never a boolean for a string)."""
    for a in allowed:
        if type(x) is type(a) and x == a:
            return x
    fail(name, "one of " + ", ".join(repr(a) for a in allowed), x, key)


def vector(x: Any, n: int, name: str, *, key: str | None = None, finite: bool = True,
           labels: Sequence[str] | None = None) -> tuple[float, ...]:
    """``x`` as a tuple of ``n`` floats: real numbers of shape ``(n,)`` (a list, a tuple or an
    array), all finite unless ``finite=False``. ``labels`` name the entries in the message of a
    non-finite one (``action: non-finite value nan at index 0 (v)``)."""
    if (type(x) is tuple or type(x) is list) and len(x) == n \
            and all(type(v) is float or type(v) is int for v in x):
        out = tuple(map(float, x))  # the common case (a pose, an action), without NumPy
        if not finite or all(map(math.isfinite, out)):
            return out
    else:
        out = tuple(array(x, name, (n,), key=key).tolist())
    if finite:
        for i, v in enumerate(out):
            if not math.isfinite(v):
                where = f" ({labels[i]})" if labels else ""
                text = f"non-finite value {v!r} at index {i}{where} in {list(out)}"
                raise ArgumentError(f"{name}: {text}" if key is None else
                                    f"{name}: {key} has a {text}")
    return out


def array(x: Any, name: str, shape: tuple, *, key: str | None = None, kind: str = "real",
          finite: bool = False) -> np.ndarray:
    """``x`` as a ``float64`` array (``kind="real"``) or a ``bool`` array (``kind="bool"``) of
    ``shape`` (``None`` for an axis of any length), all finite with ``finite=True``."""
    what = "booleans" if kind == "bool" else "numbers"
    want = "(" + ", ".join("n" if s is None else str(s) for s in shape) \
        + ("," if len(shape) == 1 else "") + ")"
    try:
        a = np.asarray(x)
    except (TypeError, ValueError):  # ragged nesting, objects NumPy cannot hold
        fail(name, f"{what} of shape {want}", x, key)
    if (a.dtype.kind != "b") if kind == "bool" else (a.dtype.kind not in _REAL):
        # an array is shown by its dtype; what the caller wrote (a list, a string) as it is
        fail(name, f"{what} of shape {want}", x, key,
             shown=f"dtype {a.dtype}" if isinstance(x, np.ndarray) else None)
    if a.shape != shape and (a.ndim != len(shape) or any(
            s is not None and s != m for s, m in zip(shape, a.shape, strict=True))):
        fail(name, f"shape {want}", x, key, shown=f"shape {a.shape}")
    if kind != "bool":
        a = a.astype(np.float64, copy=False)
        if finite and not np.isfinite(a).all():
            bad = np.flatnonzero(~np.isfinite(a.ravel()))
            where = np.unravel_index(int(bad[0]), a.shape)
            text = (f"{bad.size} non-finite value(s), the first {float(a[where])!r} at index "
                    f"{tuple(int(i) for i in where) if a.ndim > 1 else int(where[0])}")
            raise ArgumentError(f"{name}: {text}" if key is None else f"{name}: {key} has {text}")
    return a


def scenario(x: Any, name: str = "scenario"):
    """``x`` as a :class:`etsmc.Scenario`: a scenario, or the name of a shipped one or the path of
    a scenario file (:func:`etsmc.load_scenario`, whose errors are one line too)."""
    from pathlib import Path

    from etsmc.config import Scenario, load_scenario

    if isinstance(x, Scenario):
        return x
    if isinstance(x, (str, Path)):
        return load_scenario(x)
    fail(name, "a Scenario, the name of a shipped scenario or the path of a scenario file", x)
