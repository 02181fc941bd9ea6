"""The compiled metric kernels: one reducer of a run's logs (:func:`run_metrics_k`) and the
per-signal kernels it is written with.

Every metric of :data:`etsmc.metrics.registry.METRICS` is computed here and nowhere else: a single
run (:func:`etsmc.metrics.run_metrics`), the Monte Carlo batch and the tuning trials all call
:func:`run_metrics_k`. The kernels return floats, ``nan`` for "undefined".
"""

from __future__ import annotations

import math

import numpy as np

from etsmc._kernel import kernel
from etsmc.metrics.params import (
    P_SETTLE_BAND,
    P_SETTLE_FRACTION,
    P_SETTLE_HOLD,
    P_STEADY_START,
    SATURATION_TOL,
    SETTLE_FLOOR,
)
from etsmc.metrics.registry import M


@kernel
def iae_k(dt: float, e: np.ndarray) -> float:
    """Integral of ``|e|`` on a uniform grid of step ``dt``, trapezoidal rule (0 for fewer than
    two samples)."""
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
def window_max_k(e: np.ndarray, start: int) -> float:
    """``max |e|`` over ``i >= start``: ``nan`` when the window is empty or holds a ``nan``."""
    out = abs_max_k(e, start, False)
    return out if out >= 0.0 else np.nan


@kernel
def settling_time_k(dt: float, e: np.ndarray, band: float, hold: float) -> float:
    """First ``t = k dt`` after which ``|e| <= band`` at every later sample, provided at least one
    later sample exists and the error stays in the band for at least ``hold`` seconds to the end
    of the run (``(n - 1 - k) dt >= hold``, to 1e-9 of a step); ``nan`` otherwise. A non-finite
    sample is outside the band (even an infinite one)."""
    n = e.shape[0]
    last = -1
    for i in range(n):
        if not (abs(e[i]) <= band and abs(e[i]) < math.inf):
            last = i
    k = last + 1
    if k > n - 2 or (n - 1 - k) * dt < hold - 1e-9 * dt:
        return np.nan
    return k * dt


@kernel
def settle_band_k(e: np.ndarray, fraction: float, band: float) -> float:
    """The settling band of ``e``: ``band`` when it is a number, else
    ``max(fraction max |e|, SETTLE_FLOOR)`` (a ``nan`` sample is skipped in the peak)."""
    if band == band:
        return band
    return max(fraction * max(abs_max_k(e, 0, True), 0.0), SETTLE_FLOOR)


@kernel
def energy_k(dt: float, V: np.ndarray, n: int) -> float:
    """Control energy (4.9) of a zero-order-held command: ``sum_k ||V_k|| dt`` over the applied
    steps ``k < n - 1`` of the first ``n`` rows of ``V`` (``(., 2)``)."""
    acc = 0.0
    for i in range(n - 1):
        acc += math.sqrt(V[i, 0] * V[i, 0] + V[i, 1] * V[i, 1])
    return acc * dt


@kernel
def total_variation_k(x: np.ndarray, start: int, n: int, dt: float) -> float:
    """``sum |x[i+1] - x[i]|`` over the window ``start <= i < n`` per second of the window
    (``nan`` with fewer than two samples)."""
    if n - start < 2:
        return np.nan
    acc = 0.0
    for i in range(start, n - 1):
        acc += abs(x[i + 1] - x[i])
    return acc / ((n - 1 - start) * dt)


@kernel
def run_metrics_k(dt: float, n: int, E: np.ndarray, V: np.ndarray, Va: np.ndarray, d: np.ndarray,
                  dh: np.ndarray, r: np.ndarray, event: np.ndarray, lost: np.ndarray,
                  mp: np.ndarray, out: np.ndarray) -> None:
    """Every metric of :data:`etsmc.metrics.registry.METRICS` of the first ``n`` logged samples
    into ``out`` (``(N_METRICS,)``, offsets :data:`~etsmc.metrics.registry.M`); definitions in
    :mod:`etsmc.metrics.registry`, parameters ``mp`` packed by
    :meth:`etsmc.metrics.params.MetricsParams.pack`.

    ``E`` ``(., 3)`` is the true posture error (2.2), ``V`` / ``Va`` ``(., 2)`` the commanded and
    applied commands, ``d`` / ``dh`` ``(., 2)`` the disturbance and its estimate, ``r`` ``(., 2)``
    the observer's gains, ``event`` / ``lost`` ``(.,)`` the transmission flags; only the first
    ``n`` rows are read (a run that stopped early logged fewer).
    """
    start = steady_index_k(dt, n, mp[P_STEADY_START])
    frac, band, hold = mp[P_SETTLE_FRACTION], mp[P_SETTLE_BAND], mp[P_SETTLE_HOLD]
    for j, (k_iae, k_max, k_settle) in enumerate(((M.iae_x, M.max_x, M.settling_time_x),
                                                  (M.iae_y, M.max_y, M.settling_time_y),
                                                  (M.iae_theta, M.max_theta,
                                                   M.settling_time_theta))):
        e = E[:n, j]
        out[k_iae] = iae_k(dt, e)
        out[k_max] = window_max_k(e, start)
        out[k_settle] = settling_time_k(dt, e, settle_band_k(e, frac, band), hold)
    out[M.iae] = out[M.iae_x] + out[M.iae_y]
    tx, ty = out[M.settling_time_x], out[M.settling_time_y]
    out[M.settling_time] = max(tx, ty) if tx == tx and ty == ty else np.nan
    # position error: the root of the largest square (sqrt is monotonic); its RMS over the
    # same window from the same squares
    worst, nan, total = -1.0, False, 0.0
    for k in range(start, n):
        sq = E[k, 0] * E[k, 0] + E[k, 1] * E[k, 1]
        nan |= sq != sq
        worst = sq if sq > worst else worst
        total += sq
    out[M.position_error] = math.sqrt(worst) if worst >= 0.0 and not nan else np.nan
    out[M.rms_position_error] = math.sqrt(total / (n - start)) if n > start and not nan else np.nan
    out[M.initial_position_error] = (math.sqrt(E[0, 0] * E[0, 0] + E[0, 1] * E[0, 1]) if n > 0
                                     else np.nan)
    # the command: held over each step, so the last logged one is never applied
    out[M.energy] = energy_k(dt, V, n)
    out[M.energy_applied] = energy_k(dt, Va, n)
    for j, (k_peak, k_peak_applied, k_tv) in enumerate(((M.peak_v, M.peak_v_applied, M.tv_v),
                                                        (M.peak_omega, M.peak_omega_applied,
                                                         M.tv_omega))):
        pc, pa = abs_max_k(V[:n, j], 0, True), abs_max_k(Va[:n, j], 0, True)  # as drawn
        out[k_peak] = pc if pc >= 0.0 else np.nan
        out[k_peak_applied] = pa if pa >= 0.0 else np.nan
        out[k_tv] = total_variation_k(V[:, j], start, n, dt)
    differ = 0
    for k in range(n - 1):
        d0, d1 = abs(Va[k, 0] - V[k, 0]), abs(Va[k, 1] - V[k, 1])
        differ += ((d0 > SATURATION_TOL * (1.0 + abs(V[k, 0])))
                   | (d1 > SATURATION_TOL * (1.0 + abs(V[k, 1]))))
    out[M.time_saturated] = differ * dt
    out[M.saturated_fraction] = differ / (n - 1) if n > 1 else 0.0
    # transmissions
    count, first, prev, gap_min, gap_max, lost_count = 0, 0, 0, math.inf, 0.0, 0
    for k in range(n):
        lost_count += lost[k]
        if event[k]:
            if count == 0:
                first = k
            else:
                gap = (k - prev) * dt
                gap_min = gap if gap < gap_min else gap_min
                gap_max = gap if gap > gap_max else gap_max
            prev = k
            count += 1
    out[M.transmissions] = count
    out[M.lost] = lost_count
    out[M.transmissions_per_minute] = 60.0 * count / ((n - 1) * dt) if n > 1 else np.nan
    several = count >= 2
    out[M.inter_event_min] = gap_min if several else np.nan
    out[M.inter_event_max] = gap_max if several else np.nan
    out[M.inter_event_mean] = (prev - first) * dt / (count - 1) if several else np.nan
    # the observer
    for j, (k_err, k_tv, k_dh, k_r) in enumerate(((M.est_err_1, M.tv_dhat_1, M.dhat_max_1,
                                                   M.r_end_1),
                                                  (M.est_err_2, M.tv_dhat_2, M.dhat_max_2,
                                                   M.r_end_2))):
        err, err_nan = -1.0, False
        for k in range(start, n):
            a = abs(d[k, j] - dh[k, j])
            err_nan |= a != a
            err = a if a > err else err
        out[k_err] = err if err >= 0.0 and not err_nan else np.nan
        out[k_tv] = total_variation_k(dh[:, j], start, n, dt)
        out[k_dh] = window_max_k(dh[:n, j], start)
        out[k_r] = r[n - 1, j] if n > 0 else np.nan
