"""Performance metrics of Tables 2-3 and (4.9), and every other number of a run, each declared
once (:mod:`etsmc.metrics.registry`, definitions there) and computed by one compiled reducer
(:func:`etsmc.metrics.kernels.run_metrics_k`).

:func:`run_metrics` gives every metric of a result by name; :func:`metrics_json` the nested form
of ``metrics.json``; :func:`tracking_metrics` the per-error part of Tables 2-3. The Monte Carlo
batch and the tuning trials call the same reducer on their logs, so a number means the same on
every path (``tests/test_metric_paths.py`` compares them).

Undefined values are ``None``, never ``NaN``, so that everything these functions return can be
written as standard JSON (:func:`etsmc.result.dumps_json`).
"""

from __future__ import annotations

import math

import numpy as np

from etsmc.metrics.kernels import (
    energy_k,
    iae_k,
    run_metrics_k,
    settle_band_k,
    settling_time_k,
    steady_index_k,
    window_max_k,
)
from etsmc.metrics.params import (
    P_SETTLE_BAND,
    P_SETTLE_FRACTION,
    P_SETTLE_HOLD,
    P_STEADY_START,
    SATURATION_TOL,
    SETTLE_FLOOR,
    MetricsParams,
)
from etsmc.metrics.registry import ALIASES, BY_KEY, METRICS, N_METRICS, M, Metric, axis_name, metric

ERROR_NAMES = ("E_x", "E_y", "E_theta")


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def metric_row(result, params: MetricsParams | None = None) -> np.ndarray:
    """Every metric of ``result`` as one row (``(N_METRICS,)``, offsets :data:`M`; ``nan`` where
    undefined), computed by :func:`~etsmc.metrics.kernels.run_metrics_k`."""
    params = params or MetricsParams()
    n = len(result.t)
    out = np.full(N_METRICS, np.nan)
    if n == 0:
        return out
    run_metrics_k(float(result.dt), n, _f64(result.E), _f64(result.V), _f64(result.V_applied),
                  _f64(result.d), _f64(result.d_hat), _f64(result.r),
                  np.ascontiguousarray(result.event, dtype=np.bool_),
                  np.ascontiguousarray(result.lost, dtype=np.bool_), params.pack(), out)
    return out


def _defined(x: float) -> float | None:
    """``None`` for ``nan`` (undefined), the float otherwise."""
    x = float(x)
    return None if math.isnan(x) else x


def _value(m: Metric, x: float):
    v = _defined(x)
    return int(v) if m.count and v is not None else v


def run_metrics(result, params: MetricsParams | None = None) -> dict[str, float | int | None]:
    """Every metric of ``result`` by name (:data:`METRICS`), ``None`` where undefined."""
    row = metric_row(result, params)
    return {m.key: _value(m, row[i]) for i, m in enumerate(METRICS)}


def nest(values: dict) -> dict:
    """Metrics by name as the nested dictionary of ``metrics.json`` (each metric at its
    :attr:`Metric.json` path; each error's ``settled`` flag beside its settling time)."""
    out: dict = {}
    for key, v in values.items():
        *head, leaf = BY_KEY[key].json
        node = out
        for part in head:
            node = node.setdefault(part, {})
        node[leaf] = v
    for name in ERROR_NAMES:
        if name in out and "settling_time" in out[name]:
            out[name]["settled"] = out[name]["settling_time"] is not None
    return out


def metrics_json(result, params: MetricsParams | None = None) -> dict:
    """Every metric of ``result`` in the nested form of ``metrics.json``."""
    return nest(run_metrics(result, params))


def tracking_metrics(result, params: MetricsParams | None = None) -> dict:
    """The metrics of Tables 2-3 of one result, shaped as one controller entry of
    ``metrics.json``: ``{"E_x": {"iae", "max", "settling_time", "settled"}, "E_y": {...},
    "E_theta": {...}, "energy": .}``."""
    full = metrics_json(result, params)
    return {**{name: full[name] for name in ERROR_NAMES}, "energy": full["energy"]}


def actuator_metrics(result, params: MetricsParams | None = None) -> dict:
    """What the actuator stage did: ``saturated_time`` (s) and ``saturated_fraction`` (the
    applied command differed from the commanded one), the commanded and applied peaks of ``|v|``,
    ``|omega|``, and the energy (4.9) of the applied command."""
    full = metrics_json(result, params)
    return {**full["actuator"], "energy_applied": full["energy_applied"]}


def event_metrics(result, params: MetricsParams | None = None) -> dict:
    """Transmissions of a run: event count (the sample at ``t = 0`` included), events per minute,
    inter-event intervals (min, mean, max; ``None`` with fewer than two events) and lost packets.
    The event times themselves belong to the result files (``result_events.csv``)."""
    return metrics_json(result, params)["transmissions"]


def error_metrics(t: np.ndarray, e: np.ndarray, params: MetricsParams | None = None) -> dict:
    """``{"iae", "max", "settling_time", "settled"}`` of one error signal ``e`` on the uniform
    grid ``t`` (the definitions of :mod:`etsmc.metrics.registry`)."""
    params = params or MetricsParams()
    e = _f64(e)
    dt = _uniform_dt(t)
    mp = params.pack()
    band = settle_band_k(e, float(mp[P_SETTLE_FRACTION]), float(mp[P_SETTLE_BAND]))
    ts = _defined(settling_time_k(dt, e, band, float(mp[P_SETTLE_HOLD])))
    return {"iae": _defined(iae_k(dt, e)),
            "max": _defined(window_max_k(e, steady_index_k(dt, len(e), float(mp[P_STEADY_START])))),
            "settling_time": ts, "settled": ts is not None}


def _uniform_dt(t: np.ndarray) -> float:
    return float(t[1] - t[0]) if len(t) > 1 else 1.0


def iae(t: np.ndarray, e: np.ndarray) -> float | None:
    """Integral of the absolute error, trapezoidal rule (uniform grid); ``None`` if ``e`` holds a
    ``nan``."""
    return _defined(iae_k(_uniform_dt(t), _f64(e)))


def max_steady(t: np.ndarray, e: np.ndarray, start: float) -> float | None:
    """Maximum absolute error over ``t >= start``; ``None`` if the run ended before ``start``
    (or the window holds a ``nan``)."""
    e = _f64(e)
    dt = _uniform_dt(t)
    return _defined(window_max_k(e, steady_index_k(dt, len(e), float(start))))


def settling_time(t: np.ndarray, e: np.ndarray, band: float, hold: float = 0.0) -> float | None:
    """First time after which ``|e| <= band`` holds for all later samples (at least one follows,
    and at least ``hold`` seconds of them); ``None`` if the error never settles."""
    return _defined(settling_time_k(_uniform_dt(t), _f64(e), float(band), float(hold)))


def control_energy(V: np.ndarray, dt: float) -> float:
    """Control energy (4.9) of a zero-order-held command: ``sum_k ||V_k|| dt`` over applied steps."""
    V = _f64(V)
    return float(energy_k(float(dt), V, V.shape[0]))


def chattering(result, params: MetricsParams | None = None) -> dict[str, float | None]:
    """Chattering of the command: total variation per second of ``v`` and ``omega`` over the
    steady-state window (``tv_v``, ``tv_omega``; m/s^2 and rad/s^2). A smooth command tracking the
    circle has a TV of the order of its own slope; a command that switches every step has a TV of
    the order of ``2 amplitude / dt``. ``None`` with fewer than two samples in the window."""
    return metrics_json(result, params)["chattering"]


def estimation_metrics(result, params: MetricsParams | None = None) -> dict:
    """Observer accuracy over the steady-state window: max ``|d_i - d_hat_i|`` (``est_err_i``)
    and the estimate's total variation per second (``tv_dhat_i``, its chattering)."""
    obs = metrics_json(result, params)["observer"]
    return {k: obs[k] for k in ("est_err_1", "est_err_2", "tv_dhat_1", "tv_dhat_2")}


__all__ = ["ALIASES", "ERROR_NAMES", "METRICS", "SATURATION_TOL", "SETTLE_FLOOR", "M",
           "Metric", "MetricsParams", "actuator_metrics", "axis_name", "chattering",
           "control_energy", "error_metrics", "estimation_metrics", "event_metrics", "iae",
           "max_steady", "metric", "metric_row", "metrics_json", "nest", "run_metrics",
           "settling_time", "tracking_metrics"]
