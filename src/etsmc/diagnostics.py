"""Judging a finished run against what the theory checks promised (:func:`diagnose`).

The rules that set a run's status to ``degraded`` (:func:`judge`, shared with the Monte Carlo
batch through :class:`RunSummary`) and the findings that are warnings only: a run that left
Assumption 2's region (:func:`region_exit`), whose rates exceed the a priori ``Gamma`` of (3.49)
(:func:`observed_gamma`), or with an inter-event time below an informative (3.49) bound. The
a priori report is :func:`etsmc.checks.check`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from etsmc._kernel import python_function
from etsmc.config import Scenario
from etsmc.theory import ex_residual_bound

if TYPE_CHECKING:
    from etsmc.checks import Report


@dataclass(frozen=True)
class Diagnostic:
    """A finding about a finished run."""

    key: str
    message: str
    degrades: bool
    """True when the run's result is not what ``ok`` promises (status becomes ``degraded``)."""


CONVERGE_FROM, CONVERGE_FACTOR = 0.05, 0.5
"""A run that starts at least 5 cm off the reference and keeps half of that error or more over
the steady window has not converged (even inside Remark 8's set)."""
R_RUNAWAY = 10.0
"""An adaptive gain above this multiple of its a priori level ``r_bar`` has run away."""
ESTIMATE_FACTOR, ESTIMATE_MARGIN = 2.0, 0.1
"""An estimate with ``|d_hat_i| > 2 delta_1i + 0.1`` over the steady window is far outside
Assumption 3's bound."""


@dataclass(frozen=True)
class RunSummary:
    """What :func:`judge` needs of a finished run (steady window ``t >= metrics.steady_start``):
    the largest ``|E_x|``, ``|E_y|``, position error and ``|d_hat_i|`` there (``None`` when the
    run ended before the window), the initial position error and the final adaptive gains."""

    ex: float | None
    ey: float | None
    e_late: float | None
    dh: tuple[float, float] | None
    e0: float
    r_end: tuple[float, float]

    @classmethod
    def from_row(cls, row: np.ndarray) -> RunSummary:
        """The summary in a metric row (:func:`etsmc.metrics.metric_row`, offsets
        :data:`etsmc.metrics.M`): single runs and the Monte Carlo batch judge the same numbers."""
        from etsmc.metrics import M

        late = lambda v: None if not np.isfinite(v) else float(v)
        window = (row[M.max_x], row[M.max_y], row[M.position_error], row[M.dhat_max_1],
                  row[M.dhat_max_2])
        if not np.all(np.isfinite(window)):  # no steady window (or a nan in it): no verdict
            return cls(ex=None, ey=None, e_late=None, dh=None,
                       e0=float(row[M.initial_position_error]),
                       r_end=(float(row[M.r_end_1]), float(row[M.r_end_2])))
        return cls(ex=late(row[M.max_x]), ey=late(row[M.max_y]),
                   e_late=late(row[M.position_error]),
                   dh=(late(row[M.dhat_max_1]), late(row[M.dhat_max_2])),
                   e0=float(row[M.initial_position_error]),
                   r_end=(float(row[M.r_end_1]), float(row[M.r_end_2])))


def summarize_run(sc: Scenario, result) -> RunSummary:
    """The :class:`RunSummary` of a result (its metric row, :meth:`RunSummary.from_row`)."""
    from etsmc.metrics import metric_row

    return RunSummary.from_row(metric_row(result, sc.metrics))


def judge(sc: Scenario, omega_m: float, d_bar, r_bar, run: RunSummary) -> list[Diagnostic]:
    """The rules of :func:`diagnose` on a run's summary (the Monte Carlo batch judges its runs
    with them too): tracking outside Remark 8's set over the steady window, or not converging;
    an estimate far outside Assumption 3's bound ``d_bar``; an adaptive gain above
    :data:`R_RUNAWAY` times its level ``r_bar`` (``None``: no adaptive gain)."""
    out: list[Diagnostic] = []
    start = sc.metrics.steady_start
    if run.ex is not None:
        x_tol = max(ex_residual_bound(sc.surface, omega_m), sc.surface.xi)
        y_tol = sc.surface.xi
        if run.ex > x_tol or run.ey > y_tol:
            out.append(Diagnostic("tracking", f"tracking error outside Remark 8's set over t >= "
                                  f"{start:g} s: max |E_x| = {run.ex:.3g} m (set {x_tol:.3g}), "
                                  f"max |E_y| = {run.ey:.3g} m (set {y_tol:.3g})", True))
        elif run.e0 >= CONVERGE_FROM and run.e_late >= CONVERGE_FACTOR * run.e0:
            out.append(Diagnostic("tracking", f"tracking error did not converge: max position "
                                  f"error {run.e_late:.3g} m over t >= {start:g} s, "
                                  f"{run.e_late / run.e0:.2g} of the initial {run.e0:.3g} m",
                                  True))
        d_bar = np.asarray(d_bar)
        dh = np.asarray(run.dh)
        far = dh > ESTIMATE_FACTOR * d_bar + ESTIMATE_MARGIN
        if np.any(far):
            i = int(np.argmax(far))
            out.append(Diagnostic("observer.estimate", f"disturbance estimate far outside "
                                  f"Assumption 3's bound: max |d_hat_{i + 1}| = {dh[i]:.3g} "
                                  f"over t >= {start:g} s, bound delta_1{i + 1} = "
                                  f"{d_bar[i]:.3g}", True))
    if r_bar is not None and np.all(np.isfinite(run.r_end)):
        high = np.asarray(run.r_end) > R_RUNAWAY * np.asarray(r_bar)
        if np.any(high):
            i = int(np.argmax(high))
            out.append(Diagnostic("observer.gain", f"adaptive gain ran away: r_{i + 1}(T) = "
                                  f"{run.r_end[i]:.3g}, more than {R_RUNAWAY:g} x its a priori "
                                  f"level {r_bar[i]:.3g} (3.23)", True))
    return out


REGION_TOL = 1e-9
"""Relative tolerance of the post-run region check: ``x_m`` is ``|E_x(0)|`` itself when the run
starts on the region's edge."""


def region_exit(result, x_m: float, y_m: float) -> dict | None:
    """Where a run's ``|E_x|`` or ``|E_y|`` left Assumption 2's region ``(x_m, y_m)``:
    ``{"E_x": {...}, "E_y": {...}}`` with, per coordinate that left, its largest value ``max``
    (m), the time ``t`` of it, the excess ``max - bound`` and the first and last times outside;
    ``None`` when the run stayed inside."""
    out = {}
    t = np.asarray(result.t)
    for i, (name, bound) in enumerate((("E_x", x_m), ("E_y", y_m))):
        a = np.abs(np.asarray(result.E)[:, i])
        with np.errstate(invalid="ignore"):
            outside = np.flatnonzero(a > bound * (1.0 + REGION_TOL) + 1e-12)
        if outside.size:
            k = int(np.nanargmax(a))
            out[name] = {"max": float(a[k]), "t": float(t[k]), "bound": bound,
                         "excess": float(a[k] - bound), "from": float(t[outside[0]]),
                         "to": float(t[outside[-1]])}
    return out or None


def observed_gamma(sc: Scenario, result) -> dict:
    """The sum of (3.51) along a run, ``|E_x'| + w |E_y'| + |E_theta'| + |d_hat_1'| +
    |d_hat_2'|`` with ``w`` the weight of ``E_y`` in the trigger's (3.43), the rates taken as
    differences over each logged step (``E_theta``'s wrapped): ``{"sup", "t", "first"}``, its
    largest value over the run, the time of that step and its value over the first step (the
    ``t = 0`` of the article's proof)."""
    from etsmc.functions import wrap_angle

    dt = result.dt
    dE = np.diff(np.asarray(result.E), axis=0) / dt
    dE[:, 2] = [python_function(wrap_angle)(float(x)) / dt for x in np.diff(result.E[:, 2])]
    dd = np.diff(np.asarray(result.d_hat), axis=0) / dt
    w = sc.trigger.weight(sc.surface)
    total = (np.abs(dE[:, 0]) + w * np.abs(dE[:, 1]) + np.abs(dE[:, 2])
             + np.abs(dd[:, 0]) + np.abs(dd[:, 1]))
    if not total.size or not np.any(np.isfinite(total)):
        return {"sup": math.nan, "t": math.nan, "first": math.nan}
    k = int(np.nanargmax(total))
    return {"sup": float(total[k]), "t": float(result.t[k]), "first": float(total[0])}


def diagnose(sc: Scenario, result, report: Report | None = None) -> list[Diagnostic]:
    """Judge a finished run (:func:`judge` on :func:`summarize_run`); report, as warnings that
    do not degrade it, a run that left Assumption 2's region (:func:`region_exit`), whose rates
    exceed the a priori ``Gamma`` of (3.49) (:func:`observed_gamma`), or with an inter-event
    time below an informative (3.49) bound. Runs that diverged are judged by their status."""
    if report is None:
        from etsmc.checks import check

        report = check(sc)
    bd = report.bounds
    if len(result.t) < 2:
        return []
    out = judge(sc, bd["omega_m"], bd["d_bar"], bd.get("r_bar"), summarize_run(sc, result))
    left = region_exit(result, bd["x_m"], bd["y_m"]) if result.finished else None
    if left:
        said = "; ".join(f"max |{k}| = {v['max']:.4g} m at t = {v['t']:.3g} s, {v['excess']:.3g} "
                         f"m beyond {'x_m' if k == 'E_x' else 'y_m'} = {v['bound']:.4g} m "
                         f"(outside from t = {v['from']:.3g} s to {v['to']:.3g} s)"
                         for k, v in left.items())
        out.append(Diagnostic("assumption2.region", f"the error left Assumption 2's region "
                              f"Omega_E (x_m, y_m from E(0) and Remark 8's set): {said}; the a "
                              "priori bounds built on the region (b_bar, Delta_bar, r_bar, "
                              "gamma and the conditions on them) do not cover this run", False))
    t = result.t
    zeno = next((r for r in report.rows if r.key == "theorem5.zeno"), None)
    if zeno is not None and result.finished:
        seen = observed_gamma(sc, result)
        if seen["sup"] > zeno.values["Gamma"] * (1.0 + REGION_TOL):
            out.append(Diagnostic("theorem5.gamma", f"the rates of (3.51) reach "
                                  f"{seen['sup']:.4g} at t = {seen['t']:.3g} s, above the a "
                                  f"priori Gamma = {zeno.values['Gamma']:.4g} of (3.49): its "
                                  "bound delta / Gamma does not cover this run", False))
    if zeno is not None and zeno.holds:
        times = t[result.event]
        if len(times) > 1 and float(np.min(np.diff(times))) < zeno.values["bound"] - 1e-12:
            out.append(Diagnostic("theorem5.observed", f"an inter-event time "
                                  f"{float(np.min(np.diff(times))):.3g} s is below the a priori "
                                  f"bound (3.49) {zeno.values['bound']:.3g} s", False))
    return out
