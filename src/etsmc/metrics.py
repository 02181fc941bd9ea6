"""Performance metrics of Tables 2-3 and (4.9), as pure functions of a result.

The article does not define IAE, MAX or the settling time (NOTES item 8). Definitions used here,
each parameter in :class:`MetricsParams`:

IAE
    ``int_0^T |e(t)| dt`` by the trapezoidal rule on the logged samples (m or rad times s; the
    article prints it in m / rad).
MAX
    ``max |e(t)|`` over the steady-state window ``t >= steady_start`` (default: the second half
    of a 60 s run), the "maximum steady-state error"; ``None`` when the run ended before
    ``steady_start`` or the window holds a ``NaN``.
Settling time
    The smallest logged ``t_s`` such that ``|e(t)| <= band`` for every logged ``t >= t_s``, with
    ``band = max(settle_fraction * max_t |e(t)|, SETTLE_FLOOR)`` (default 1 % of the peak
    error; the floor of 1e-12 m or rad keeps an error that is rounding noise all along, as for a
    robot started on its reference, from "never settling"), or the absolute ``settle_band``
    when that is given, provided the signal then stays in the band for at least
    one more sample: ``t_s <= T - dt`` (``T`` the last logged time). A signal that is in the band
    only at the last sample, or not even there, has not settled: the settling time is then
    ``None`` (``null`` in JSON) and the metric dict says ``"settled": false``. A non-finite
    sample is outside every band. Of the usual bands (5 %, 2 %, 1 % of the peak) the 1 % band is
    the one consistent with the article's Table 2 for both ``E_x`` and ``E_y``;
    ``docs/reproduction.md`` shows every band.
Chattering (beyond the article)
    Total variation per second of ``v`` and ``omega`` over the steady-state window
    (:func:`chattering`).
Energy
    ``E_u(T) = int_0^T ||V_c(tau)|| dtau``, Eq. (4.9), Euclidean norm of ``[v, omega]`` (mixed
    units, as in the article). The command is held over each step, so the sum
    ``sum_k ||V_k|| dt`` is the exact integral.

Undefined values are ``None``, never ``NaN``, so that everything these functions return can be
written as standard JSON (:func:`etsmc.result.dumps_json`; an infinite value, e.g. the IAE of a
diverged run, becomes ``null`` there). The compiled kernels (``*_k``), which return floats only,
use ``nan`` for "undefined"; the Python functions turn it into ``None``.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.params import STRICT

ERROR_NAMES = ("E_x", "E_y", "E_theta")
SETTLE_FLOOR = 1e-12
"""Smallest relative settling band, m or rad (module docstring)."""


@dataclass(frozen=True, config=STRICT)
class MetricsParams:
    """Parameters of the metric definitions (see module docstring)."""

    settle_fraction: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.01
    """Settling band relative to the peak absolute error (dimensionless)."""
    settle_band: Annotated[float, Field(gt=0.0)] | None = None
    """Absolute settling band (m or rad); overrides ``settle_fraction`` when set."""
    steady_start: Annotated[float, Field(ge=0.0)] = 30.0
    """Start of the steady-state window for MAX, s."""


@kernel
def iae_k(dt: float, e: np.ndarray) -> float:
    """Integral of ``|e|`` on a uniform grid of step ``dt``, trapezoidal rule."""
    n = e.shape[0]
    if n < 2:
        return 0.0
    acc = 0.5 * (abs(e[0]) + abs(e[n - 1]))
    for i in range(1, n - 1):
        acc += abs(e[i])
    return acc * dt


@kernel(inline=False)
def steady_index_k(dt: float, n: int, start: float) -> int:
    """The first ``k`` of ``0 .. n`` with ``k dt >= start`` (to 1e-12 s), ``n`` if none: the
    start of the steady-state window, found without testing every sample."""
    bound = start - 1e-12
    x = bound / dt
    k = 0 if not x > 0.0 else (n if x >= n else int(math.ceil(x)))
    while k > 0 and (k - 1) * dt >= bound:  # the rounding of x / dt, either way
        k -= 1
    while k < n and not k * dt >= bound:
        k += 1
    return k


@kernel(inline=False)  # one compiled copy, called (not inlined) by the metrics below
def abs_max_k(e: np.ndarray, start: int, skip_nan: bool) -> float:
    """``max |e[i]|`` over ``i >= start``; ``-1.0`` when there is no sample (or, with
    ``skip_nan``, no sample but ``nan`` ones); a ``nan`` sample gives ``nan`` unless
    ``skip_nan``. Four interleaved maxima (a maximum does not depend on the order), so that four
    comparisons run at once: about four times faster than one running maximum."""
    n = e.shape[0]
    o0 = o1 = o2 = o3 = -1.0
    nan = False
    i = start
    while i + 4 <= n:
        a0, a1, a2, a3 = abs(e[i]), abs(e[i + 1]), abs(e[i + 2]), abs(e[i + 3])
        nan |= (a0 != a0) | (a1 != a1) | (a2 != a2) | (a3 != a3)
        o0 = a0 if a0 > o0 else o0
        o1 = a1 if a1 > o1 else o1
        o2 = a2 if a2 > o2 else o2
        o3 = a3 if a3 > o3 else o3
        i += 4
    while i < n:
        a0 = abs(e[i])
        nan |= a0 != a0
        o0 = a0 if a0 > o0 else o0
        i += 1
    if nan and not skip_nan:
        return np.nan
    o0 = o1 if o1 > o0 else o0
    o2 = o3 if o3 > o2 else o2
    return o2 if o2 > o0 else o0


@kernel
def max_steady_k(dt: float, e: np.ndarray, start: float) -> float:
    """Maximum of ``|e|`` over ``t = k dt >= start``; ``nan`` if the run ended before ``start``
    or a sample of the window is ``nan``."""
    out = abs_max_k(e, steady_index_k(dt, e.shape[0], start), False)
    return out if out >= 0.0 else np.nan


@kernel
def settling_time_k(dt: float, e: np.ndarray, band: float) -> float:
    """First ``t = k dt`` after which ``|e| <= band`` for every later sample, provided at least
    one later sample exists (``k <= n - 2``); ``nan`` if the error never settles. A non-finite
    sample is outside the band (even an infinite one)."""
    n = e.shape[0]
    last = -1
    for i in range(n):
        if not (abs(e[i]) <= band and abs(e[i]) < math.inf):
            last = i
    if last + 1 > n - 2:
        return np.nan
    return (last + 1) * dt


@kernel
def peak_k(e: np.ndarray) -> float:
    """``max |e|``, ``0`` for no sample (a ``nan`` sample is skipped)."""
    return max(abs_max_k(e, 0, True), 0.0)


@kernel
def max_abs_k(e: np.ndarray) -> float:
    """``numpy.max(numpy.abs(e))`` without the temporary: ``nan`` if a sample is ``nan``; ``e``
    must not be empty."""
    return abs_max_k(e, 0, False)


@kernel
def differ_count_k(a: np.ndarray, b: np.ndarray) -> int:
    """Number of rows of the ``(n, 2)`` arrays ``a`` and ``b`` that differ in either column."""
    count = 0
    for i in range(a.shape[0]):
        count += (a[i, 0] != b[i, 0]) | (a[i, 1] != b[i, 1])  # no branch
    return count


@kernel
def energy_k(dt: float, V: np.ndarray) -> float:
    """Control energy (4.9) of a zero-order-held command: ``sum_k ||V_k|| dt`` over the applied
    steps (every logged step but the last)."""
    acc = 0.0
    for i in range(V.shape[0] - 1):
        acc += math.sqrt(V[i, 0] * V[i, 0] + V[i, 1] * V[i, 1])
    return acc * dt


def _uniform_dt(t: np.ndarray) -> float:
    return float(t[1] - t[0]) if len(t) > 1 else 1.0


def _defined(x: float) -> float | None:
    """``None`` for ``nan`` (undefined), the float otherwise."""
    x = float(x)
    return None if math.isnan(x) else x


def iae(t: np.ndarray, e: np.ndarray) -> float | None:
    """Integral of the absolute error, trapezoidal rule (uniform grid); ``None`` if ``e`` holds a
    ``nan``."""
    return _defined(iae_k(_uniform_dt(t), np.ascontiguousarray(e, dtype=np.float64)))


def max_steady(t: np.ndarray, e: np.ndarray, start: float) -> float | None:
    """Maximum absolute error over ``t >= start``; ``None`` if the run ended before ``start``
    (or the window holds a ``nan``)."""
    return _defined(max_steady_k(_uniform_dt(t), np.ascontiguousarray(e, dtype=np.float64),
                                 float(start)))


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> float | None:
    """First time after which ``|e| <= band`` holds for all later samples, at least one of which
    follows it; ``None`` if the error never settles (see the module docstring)."""
    return _defined(settling_time_k(_uniform_dt(t), np.ascontiguousarray(e, dtype=np.float64),
                                    float(band)))


def control_energy(V: np.ndarray, dt: float) -> float:
    """Control energy (4.9) of a zero-order-held command: ``sum_k ||V_k|| dt`` over applied steps."""
    return float(energy_k(float(dt), np.ascontiguousarray(V, dtype=np.float64)))


def chattering(t: np.ndarray, V: np.ndarray, start: float) -> dict[str, float | None]:
    """Chattering of the command: total variation per second over ``t >= start``.

    ``TV_j = sum_k |V_j(t_{k+1}) - V_j(t_k)| / (t_end - start)`` for ``v`` and ``omega`` (m/s^2 and
    rad/s^2). A smooth command tracking the circle has a TV of the order of its own slope; a
    command that switches every step has a TV of the order of ``2 amplitude / dt``. ``None``
    with fewer than two samples in the window.
    """
    mask = t >= start - 1e-12
    if np.count_nonzero(mask) < 2:
        return {"tv_v": None, "tv_omega": None}
    span = float(t[mask][-1] - t[mask][0])
    tv = np.sum(np.abs(np.diff(V[mask], axis=0)), axis=0) / span
    return {"tv_v": _defined(tv[0]), "tv_omega": _defined(tv[1])}


def estimation_metrics(t: np.ndarray, d: np.ndarray, d_hat: np.ndarray, start: float) -> dict:
    """Observer accuracy over ``t >= start``: max ``|d_i - d_hat_i|`` and the estimate's total
    variation per second (its chattering), per channel; ``None`` where the window holds too few
    samples (none for the error, fewer than two for the variation)."""
    mask = t >= start - 1e-12
    count = int(np.count_nonzero(mask))
    out: dict[str, float | None] = {"est_err_1": None, "est_err_2": None,
                                    "tv_dhat_1": None, "tv_dhat_2": None}
    if count >= 1:
        err = np.max(np.abs(d[mask] - d_hat[mask]), axis=0)
        out["est_err_1"], out["est_err_2"] = _defined(err[0]), _defined(err[1])
    if count >= 2:
        span = float(t[mask][-1] - t[mask][0])
        tv = np.sum(np.abs(np.diff(d_hat[mask], axis=0)), axis=0) / span
        out["tv_dhat_1"], out["tv_dhat_2"] = _defined(tv[0]), _defined(tv[1])
    return out


def actuator_metrics(result) -> dict:
    """What the actuator stage did (beyond the article): the time during which the applied
    command differed from the commanded one (limits or faults), s, and its share of the run, and
    the largest commanded and applied ``|v|``, ``|omega|``."""
    V, Va = np.asarray(result.V), np.asarray(result.V_applied)
    steps = V[:-1] if len(V) > 1 else V  # the last command is logged, never applied
    differs = np.any(np.abs(Va[: len(steps)] - steps) > 1e-12 * (1.0 + np.abs(steps)), axis=1)
    peak = lambda a, i: float(np.nanmax(np.abs(a[:, i]))) if len(a) else None
    return {"saturated_time": float(np.sum(differs) * result.dt),
            "saturated_fraction": float(np.mean(differs)) if len(differs) else 0.0,
            "peak_commanded": {"v": peak(V, 0), "omega": peak(V, 1)},
            "peak_applied": {"v": peak(Va, 0), "omega": peak(Va, 1)}}


def event_metrics(result) -> dict:
    """Transmissions of a run: event count (the sample at ``t = 0`` included), inter-event
    intervals (min, mean, max; ``None`` with fewer than two events) and lost packets.

    The event times themselves are bulky (one per transmission): they belong to the result
    files (:meth:`etsmc.result.Result.save` with ``events=True``), not to this summary."""
    times = result.t[np.asarray(result.event, dtype=bool)]
    gaps = np.diff(times)
    stats = ({"min": float(gaps.min()), "mean": float(gaps.mean()), "max": float(gaps.max())}
             if len(gaps) else {"min": None, "mean": None, "max": None})
    return {"events": len(times), "inter_event": stats, "lost": int(np.sum(result.lost))}


def error_metrics(t: np.ndarray, e: np.ndarray, params: MetricsParams) -> dict:
    """``{"iae", "max", "settling_time", "settled"}`` of one error signal.

    ``settling_time`` is ``None`` exactly when ``settled`` is ``False``; ``max`` is ``None``
    when the run ended before ``params.steady_start``.
    """
    band = params.settle_band if params.settle_band is not None else max(
        params.settle_fraction * float(peak_k(np.ascontiguousarray(e, dtype=np.float64))),
        SETTLE_FLOOR)
    ts = settling_time(t, e, band)
    return {"iae": iae(t, e), "max": max_steady(t, e, params.steady_start),
            "settling_time": ts, "settled": ts is not None}


def tracking_metrics(result, params: MetricsParams | None = None) -> dict:
    """Metrics of one result, shaped as one controller entry of ``metrics.json``.

    ``{"E_x": {"iae", "max", "settling_time", "settled"}, "E_y": {...}, "E_theta": {...},
    "energy": .}``
    """
    params = params or MetricsParams()
    out: dict = {name: error_metrics(result.t, result.E[:, i], params)
                 for i, name in enumerate(ERROR_NAMES)}
    out["energy"] = _defined(control_energy(result.V, result.dt))
    return out
