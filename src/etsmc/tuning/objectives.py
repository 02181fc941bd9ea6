"""From a trial's outcomes to its objective values and constraint margins.

A trial is scored on its robustness set: the outcome rows of :func:`etsmc.montecarlo.run_batch`
(columns :data:`etsmc.montecarlo.OUTCOMES`: the status, the success and every metric of
:data:`etsmc.metrics.METRICS`, computed by the same reducer as a single run's). Each metric is
read per run over the runs that finished (status ok or degraded), and reduced by its statistic.
A constraint is a margin ``c``: ``c <= 0`` holds, ``c > 0`` is violated by ``c`` (NSGA-II's
constrained domination ranks infeasible trials by their total violation, so the margins are
scaled to be comparable: relative shortfalls). A check row's margin is its largest over the
trial's nominal scenario and the runs of its robustness set.
"""

from __future__ import annotations

import fnmatch
import math

import numpy as np

from etsmc.metrics import metric as registered
from etsmc.montecarlo import FINISHED, OUTCOMES
from etsmc.tuning.spec import METRICS, TuneSpec, statistic

COLUMNS = OUTCOMES
_COL = {name: i for i, name in enumerate(COLUMNS)}
SUMMARY_METRICS = tuple(k for k in METRICS if registered(k).group != "observer")
"""The metrics whose mean and max ``trials.csv`` holds for every trial."""


def finished(out: np.ndarray) -> np.ndarray:
    """Runs that reached their end: status ok, or degraded (:data:`STATUS_DEGRADED`; a degraded
    run is never a success, the ``success`` column says so)."""
    return np.isin(out[:, _COL["status"]], FINISHED)


def per_run(out: np.ndarray, metric: str, horizon: float) -> np.ndarray:
    """The metric of every finished run (:func:`finished`); an error that never settles counts
    as settling at the ``horizon``."""
    rows = out[finished(out)]
    v = rows[:, _COL[registered(metric).key]]
    if registered(metric).key.startswith("settling_time"):
        return np.where(np.isnan(v), horizon, v)
    return v


def summary(out: np.ndarray, horizon: float) -> dict[str, float]:
    """Every metric's statistics over the finished runs, and the finished and success rates."""
    res: dict[str, float] = {
        "finished": float(np.mean(finished(out))),
        "success": float(np.mean(out[:, _COL["success"]] == 1)),
    }
    for metric in SUMMARY_METRICS:
        v = per_run(out, metric, horizon)
        for stat in ("mean", "max"):
            res[f"{stat}_{metric}"] = statistic(v, stat)
    return res


def objective_values(spec: TuneSpec, out: np.ndarray, horizon: float) -> list[float]:
    """The objective values of a trial (``inf`` when no run of its set finished)."""
    values = []
    for obj in spec.objective:
        v = statistic(per_run(out, obj.metric, horizon), obj.stat)
        if obj.direction == "maximize" and not math.isfinite(v):
            v = -math.inf
        values.append(v)
    return values


def metric_margins(spec: TuneSpec, out: np.ndarray, horizon: float) -> dict[str, float]:
    """Margins of the limits, the success rate and the finished rate (``<= 0`` holds)."""
    margins: dict[str, float] = {}
    margins["finished"] = spec.min_finished - float(np.mean(finished(out)))
    if spec.min_success > 0.0:
        margins["success"] = spec.min_success - float(np.mean(out[:, _COL["success"]] == 1))
    for lim in spec.limit:
        v = statistic(per_run(out, lim.metric, horizon), lim.stat)
        worst = math.inf if math.isnan(v) else 0.0  # undefined (no steady window): not met
        if lim.max is not None:
            worst = max(worst, _relative(v - lim.max, lim.max))
        if lim.min is not None:
            worst = max(worst, _relative(lim.min - v, lim.min))
        margins[f"limit.{lim.name}"] = worst if math.isfinite(worst) else 1e9
    return margins


def check_margins(spec: TuneSpec, report) -> dict[str, float]:
    """Margins of the theory-check rows the spec names (:attr:`TuneSpec.checks`): a relative
    shortfall where the row states ``required`` and ``actual`` numbers, 1 otherwise; 0 for a row
    that holds."""
    margins: dict[str, float] = {}
    for row in report.rows:
        if row.holds is None or not any(fnmatch.fnmatchcase(row.key, p) for p in spec.checks):
            continue
        if row.holds:
            margins[f"check.{row.key}"] = 0.0
            continue
        req, act = row.values.get("required"), row.values.get("actual")
        short = 1.0
        try:
            r = np.atleast_1d(np.asarray(req, dtype=float))
            a = np.atleast_1d(np.asarray(act, dtype=float))
            if r.shape == a.shape and r.size:
                gap = np.max((r - a) / np.maximum(np.abs(r), 1e-12))
                short = float(gap) if gap > 0 else 1e-3
        except (TypeError, ValueError):
            pass
        margins[f"check.{row.key}"] = min(short, 1e6)
    return margins


def draws_margins(spec: TuneSpec, reports: list) -> dict[str, float]:
    """The margin of each constrained check row over several reports (the nominal scenario and
    every run of the robustness set, :func:`etsmc.tuning.evaluate.check_reports`): the largest,
    so that a trial meets a row only if the row holds in every one."""
    margins: dict[str, float] = {}
    for report in reports:
        for key, margin in check_margins(spec, report).items():
            margins[key] = max(margins.get(key, margin), margin)
    return margins


def draws_failing(spec: TuneSpec, reports: list) -> dict[str, int]:
    """For each constrained check row, in how many of the ``reports`` it is violated."""
    counts: dict[str, int] = {}
    for report in reports:
        for key, margin in check_margins(spec, report).items():
            counts[key] = counts.get(key, 0) + (margin > 0.0)
    return counts


def _relative(excess: float, bound: float) -> float:
    return excess / max(abs(bound), 1e-12)


def matched_checks(spec: TuneSpec, report) -> list[str]:
    """Keys of the check rows the spec's patterns select."""
    return [row.key for row in report.rows
            if any(fnmatch.fnmatchcase(row.key, p) for p in spec.checks)]


__all__ = ["COLUMNS", "check_margins", "draws_failing", "draws_margins", "matched_checks",
           "metric_margins", "objective_values", "per_run", "summary"]
