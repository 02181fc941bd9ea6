"""The theory calculator: every condition the article states for a scenario's components,
evaluated from a priori bounds of the scenario, never from a simulated run.

:func:`check` returns a :class:`Report` whose rows read ``condition | equation | required |
actual | holds``. ``holds`` is ``True``, ``False`` (violated) or ``None`` (a bound, a premise or a
statement that says nothing here, with the reason in ``actual``). The same report guards every
run (:func:`guard`: one warning summarising the violated conditions, or an error under
``simulation.on_violation = "error"``), and :func:`diagnose` judges a finished run (status
``degraded`` when its tracking or observer visibly broke down; a warning when it left
Assumption 2's region or outran (3.49)'s ``Gamma``).

The report is the scenario's assumptions (below) followed by what its components contribute
(:mod:`etsmc.conditions`): each component carries its own rows (``conditions(ctx)``, then the
sampled loop's ``loop_conditions(ctx)``) and reads what the components before it contribute
(the observer's estimation bounds, the controller's command bound and gains) from one context,
in a fixed role order. The article's rows live in the components they are about: the adaptive
observer (:mod:`etsmc.observers.adaptive_conditions`), the null observer, the proposed laws
(:mod:`etsmc.controllers.proposed_conditions`), the article's trigger
(:mod:`etsmc.triggers.article_conditions`), the limited actuator. This module never asks what
kind a component is.

Readings (:data:`etsmc.theory.GAMMA_READINGS`, :data:`etsmc.theory.BETA1_READINGS`): a row
whose verdict depends on how the article is read keeps in ``holds`` the verdict under the
default reading (the one the article's proof needs) and in ``values["readings"]`` the verdict
under each, with ``values["reading"]`` naming the default: Theorem 1's ``Gamma_i`` ("proof",
(3.20), or "statement") for ``theorem3.*`` and ``theorem4.*``, and (3.45)'s ``beta_3`` in the
bound of ``beta_1`` ("B" or "A") for ``theorem4.beta1.*`` (keys ``"proof, B"``, ...).

A priori bounds (:class:`Bounds`), all from the scenario file:

- Assumption 1: ``v_m = sup |v_r|``, ``omega_m = sup |omega_r|``, ``g = inf |omega_r|`` and
  ``omega_dot_m = sup |omega_r'|`` over ``[0, T]``, from the reference signals sampled on a grid of
  step ``h`` and widened by the derivative bound times ``h / 2`` (so they are bounds, not samples);
- Assumption 2: the article prescribes a region ``Omega_E`` but gives no ``x_m``, ``y_m``. etsmc
  takes the smallest region that holds the initial error and Remark 8's residual set:
  ``x_m = max(|E_x(0)|, lambda omega_m f_2(xi))``, ``y_m = max(|E_y(0)|, xi)``. This is a premise
  (the theorems assume the error stays there), not something an a priori check can establish;
  :func:`diagnose` reports a run that leaves it;
- Assumption 3: ``delta_1i = sup |d_i|``, ``delta_2i = sup |d_i'|`` (sums of amplitudes);
- ``b_bar`` of (A.18), ``Delta_bar_i`` from ``Delta = B d`` (Remark 3), and the level the adaptive
  gain tends to, ``r_bar_i = Delta_bar_i / mu_3i + epsilon_i`` (the zero of (3.23)'s ``zeta``
  with ``u_eq = Delta``, Theorem 2).
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from etsmc._kernel import python_function
from etsmc._memo import per_object
from etsmc.components.contract import Context
from etsmc.conditions import (
    CONTRIBUTIONS,
    ROLE_ORDER,
    Bounds,
    CheckContext,
    Command,
    Row,
    fmt,
    hold_time,
)
from etsmc.config import Scenario, ScenarioError
from etsmc.diagnostics import (
    CONVERGE_FACTOR,
    CONVERGE_FROM,
    ESTIMATE_FACTOR,
    ESTIMATE_MARGIN,
    R_RUNAWAY,
    Diagnostic,
    RunSummary,
    diagnose,
    judge,
    observed_gamma,
    region_exit,
    summarize_run,
)
from etsmc.plant import posture_error
from etsmc.result import jsonable
from etsmc.surface import sliding_variable
from etsmc.theory import b_bound, ex_residual_bound, inter_event_gamma

__all__ = ["CONVERGE_FACTOR", "CONVERGE_FROM", "ESTIMATE_FACTOR", "ESTIMATE_MARGIN", "MAX_GRID",
           "R_RUNAWAY", "Bounds", "CheckContext", "CheckError", "CheckWarning", "Diagnostic",
           "Report", "Row", "RunSummary", "adaptive_level", "bounds", "check", "command_bound",
           "diagnose", "ex_residual_bound", "guard", "hold_time", "judge", "observed_gamma",
           "region", "region_exit", "summarize_run", "zeno_bound"]

MAX_GRID = 2_000_000
"""Largest number of samples of the reference signals used for Assumption 1's bounds."""


class CheckError(ScenarioError):
    """A scenario refused because a condition is violated and ``on_violation = "error"``."""


class CheckWarning(UserWarning):
    """A violated condition of the theory checks (the run goes on)."""


@dataclass(frozen=True)
class Report:
    """All rows for one scenario."""

    scenario: str
    rows: list[Row]
    bounds: dict

    @property
    def violated(self) -> list[Row]:
        return [r for r in self.rows if r.holds is False]

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "bounds": jsonable(self.bounds),
                "violated": [r.key for r in self.violated],
                "rows": [jsonable(asdict(r)) for r in self.rows]}

    def to_text(self) -> str:
        """A plain-text table (``condition | equation | required | actual | holds``)."""
        head = ("condition", "equation", "required", "actual", "holds")
        body = [(r.condition, r.equation, r.required, r.actual, r.holds_text())
                for r in self.rows]
        widths = [min(60, max(len(x[i]) for x in [head, *body])) for i in range(5)]
        line = lambda cells: " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True))
        lines = [line(head), "-+-".join("-" * w for w in widths), *map(line, body)]
        n = len(self.violated)
        lines.append(f"\n{self.scenario}: {n} condition{'s' * (n != 1)} violated"
                     + ("" if not n else ": " + ", ".join(r.key for r in self.violated)))
        return "\n".join(lines)


def region(surf, omega_m: float, E0, d_bar) -> tuple[float, float, float, np.ndarray]:
    """``(x_m, y_m, b_bar, Delta_bar)``: Assumption 2's region from the initial error ``E0``
    (module docstring), ``b_bar`` of (A.18) and the bound of ``Delta = B d`` (Remark 3)."""
    x_m = max(abs(E0[0]), ex_residual_bound(surf, omega_m))
    y_m = max(abs(E0[1]), surf.xi)
    b_bar = b_bound(surf, omega_m, x_m, y_m)
    with np.errstate(invalid="ignore"):  # an infinite b_bar times a zero disturbance
        delta_bar = np.array([d_bar[0] + b_bar * d_bar[1], d_bar[1]])
    return x_m, y_m, b_bar, delta_bar


def bounds(sc: Scenario) -> Bounds:
    """The a priori bounds of Assumptions 1-3 for ``sc`` (module docstring)."""
    T, dt = sc.simulation.duration, sc.simulation.dt
    ref = sc.reference
    n = int(min(MAX_GRID, max(2001, math.ceil(T / dt) + 1)))
    rb = ref.bounds(T, n)
    g, v_m, omega_m, omega_dot_m, t_g = rb.g, rb.v_m, rb.omega_m, rb.omega_dot_m, rb.t_g
    row0 = ref.sample(np.array([0.0]))[0]
    E0 = np.array(posture_error(tuple(sc.robot.initial_pose), row0))
    surf = sc.surface
    dist = sc.disturbance.signal()
    d_bar, d_dot_bar = dist.bound(), dist.rate_bound()
    x_m, y_m, b_bar, delta_bar = region(surf, omega_m, E0, d_bar)
    s0 = np.array(sliding_variable(tuple(E0), float(row0[4]), surf.pack()))
    return Bounds(T, dt, v_m, omega_m, g, float(t_g), omega_dot_m, x_m, y_m, d_bar, d_dot_bar,
                  b_bar, delta_bar, E0, s0)


def check(sc: Scenario) -> Report:
    """Every condition the article states for ``sc``'s components (module docstring): the
    assumptions, then what the components contribute (:mod:`etsmc.conditions`), in the role
    order :data:`etsmc.conditions.ROLE_ORDER`: each component's result for the later ones
    (:data:`etsmc.conditions.CONTRIBUTIONS`) and its ``conditions(ctx)``, then every
    component's ``loop_conditions(ctx)``."""
    b = bounds(sc)
    ctx = CheckContext.of(b, sc)
    rows = _assumptions(sc, b)
    for role in ROLE_ORDER:
        record = getattr(sc, role)
        ctx = _contribute(sc, role, record, ctx)
        rows += _unstated(role, record, ctx) + _rows_of(sc, role, record, "conditions", ctx)
    for role in ROLE_ORDER:
        rows += _rows_of(sc, role, getattr(sc, role), "loop_conditions", ctx)
    bd = {k: v for k, v in asdict(b).items()}
    est = ctx.estimation
    bd["gamma"] = None if est is None else est.default[1]
    bd["r_bar"] = None if est is None else est.level
    return Report(sc.name, rows, bd)


def _call(sc: Scenario, role: str, record, method: str, ctx: CheckContext):
    """``record.method(ctx)``, or ``None`` when the record has no such method; a plug-in's
    exception becomes one line naming the role, the kind and the method."""
    fn = getattr(record, method, None)
    if not callable(fn):
        return None
    try:
        return fn(ctx)
    except Exception as exc:  # a plug-in's bug: say whose, in one line
        raise ScenarioError(f"{sc.name}: {role} kind {record.kind!r}: {method}(bounds) raised "
                            f"{type(exc).__name__}: {exc}") from None


def _contribute(sc: Scenario, role: str, record, ctx: CheckContext) -> CheckContext:
    """``ctx`` with the role's result for the later components
    (:data:`etsmc.conditions.CONTRIBUTIONS`) filled in from ``record``."""
    if role not in CONTRIBUTIONS:
        return ctx
    method, name = CONTRIBUTIONS[role]
    return replace(ctx, **{name: _call(sc, role, record, method, ctx)})


def _rows_of(sc: Scenario, role: str, record, method: str, ctx: CheckContext) -> list[Row]:
    """The rows of ``record.method(ctx)`` (none without the method); a result that is not rows
    is refused in one line naming the component."""
    found = list(_call(sc, role, record, method, ctx) or [])
    bad = [r for r in found if not isinstance(r, Row)]
    if bad:
        raise ScenarioError(f"{sc.name}: {role} kind {record.kind!r}: {method}(bounds) must "
                            f"return etsmc.checks.Row records, got {type(bad[0]).__name__}")
    return found


def _unstated(role: str, record, ctx: CheckContext) -> list[Row]:
    """What the report says of a component that declares nothing the later rows need: an
    observer without estimation bounds (the conditions needing ``gamma`` are not evaluated), a
    controller without conditions (the article states none for it)."""
    if role == "observer" and ctx.estimation is None:
        return [Row("theorem1.other", f"Observer {record.name}: no a priori residual set",
                    "Theorem 1", "-", "the article states Theorem 1 for the adaptive observer "
                    "(3.6) only; conditions needing gamma are not evaluated", None)]
    if role == "controller" and not callable(getattr(record, "conditions", None)):
        return [Row(f"controller.{record.name}", f"Controller {record.name}: no conditions",
                    "-", "-", "no conditions: the article states none for this kind, and the "
                    "kind adds none of its own (conditions(ctx))", None)]
    return []


def adaptive_level(obs, delta_bar) -> np.ndarray:
    """The level ``r_bar_i`` an observer's adaptive gain tends to for the bound ``delta_bar`` of
    ``Delta = B d`` (Theorem 2): what the observer declares (``obs.adaptive_level``,
    :func:`etsmc.observers.adaptive_conditions.adaptive_level` for (3.6))."""
    return obs.adaptive_level(delta_bar)


def _assumptions(sc: Scenario, b: Bounds) -> list[Row]:
    rows = [Row("assumption1.g", "Assumption 1: omega_r bounded away from zero",
                "Assumption 1", "g = inf |omega_r| > 0 over [0, T]",
                f"inf |omega_r| = {fmt(b.g)} rad/s (near t = {b.t_g:.4g} s)", b.g > 0.0,
                "E_y is not controlled while omega_r = 0 (surface (3.1) loses E_y); "
                "T_rs (3.41) is undefined; expect E_y to stay near its value then",
                {"g": b.g, "t": b.t_g})]
    rows.append(Row("assumption1.bounds", "Assumption 1: reference bounds", "Assumption 1",
                    "|v_r| <= v_m, |omega_r| <= omega_m, |omega_r'| <= omega_dot_m",
                    f"v_m = {fmt(b.v_m)} m/s, omega_m = {fmt(b.omega_m)} rad/s, omega_dot_m = "
                    f"{fmt(b.omega_dot_m)} rad/s^2", None,
                    values={"v_m": b.v_m, "omega_m": b.omega_m, "omega_dot_m": b.omega_dot_m}))
    rows.append(Row("assumption2.region", "Assumption 2: error region Omega_E (premise)",
                    "Assumption 2", "|E_x| < x_m, |E_y| < y_m, |E_theta| <= pi for all t",
                    f"x_m = {fmt(b.x_m)} m, y_m = {fmt(b.y_m)} m (from E(0) = "
                    f"({b.E0[0]:.3g}, {b.E0[1]:.3g}, {b.E0[2]:.3g}) and Remark 8's set); "
                    "assumed, not checkable before a run", None,
                    values={"x_m": b.x_m, "y_m": b.y_m}))
    rows.append(Row("assumption3.bounds", "Assumption 3: disturbance bounds", "(2.12)",
                    "|d_i| < delta_1i, |d_i'| < delta_2i", f"delta_1 = ({fmt(b.d_bar[0])}, "
                    f"{fmt(b.d_bar[1])}), delta_2 = ({fmt(b.d_dot_bar[0])}, {fmt(b.d_dot_bar[1])})",
                    None, values={"delta_1": b.d_bar, "delta_2": b.d_dot_bar}))
    return rows


def command_bound(sc: Scenario, b: Bounds, points: int = 7, t: float | None = None
                  ) -> tuple[float, float]:
    """``(max |v|, max |omega|)`` of the controller's command over ``Omega_E`` on a grid
    (``points`` values of each of ``E_x, E_y, E_theta``, ``omega_r`` at ``+-omega_m``, ``v_r``
    at ``+-v_m``, ``omega_r'`` at ``+-omega_dot_m`` and ``d_hat`` at the corners of
    ``+-delta_1``, at time ``t``, the end of the run by default): a grid estimate of the
    supremum from below, not a bound; the theory's bound for (3.29) / (3.42) is
    :func:`etsmc.theory.command_sup`."""
    ctrl = sc.controller
    t = b.T if t is None else t
    compute = python_function(ctrl.compute)
    p = np.ascontiguousarray(ctrl.pack(Context.of(sc)), dtype=np.float64)
    vs, ws = 0.0, 0.0
    corners = [(s1 * b.d_bar[0], s2 * b.d_bar[1]) for s1 in (1, -1) for s2 in (1, -1)]
    for ex in np.linspace(-b.x_m, b.x_m, points):
        for ey in np.linspace(-b.y_m, b.y_m, points):
            for eth in np.linspace(-math.pi, math.pi, points):
                E = (float(ex), float(ey), float(eth))
                for wr, vr, dw in itertools.product({b.omega_m, -b.omega_m}, {b.v_m, -b.v_m},
                                                    {b.omega_dot_m, -b.omega_dot_m}):
                    ref = np.array([0.0, 0.0, 0.0, vr, wr, 0.0, dw])
                    x = np.ascontiguousarray(ctrl.initial_state(Context.of(
                        sc, E0=np.array(E), ref0=ref)), dtype=np.float64)
                    for dh in corners:
                        with np.errstate(all="ignore"):
                            V = compute(p, x.copy(), t, sc.simulation.dt, E, ref, dh)[0]
                        if np.isfinite(V[0]) and np.isfinite(V[1]):
                            vs, ws = max(vs, abs(V[0])), max(ws, abs(V[1]))
    return vs, ws


_UNSET = object()
"""``zeno_bound``'s ``command`` when not given: the controller's, computed from the scenario."""


def zeno_bound(sc: Scenario, b: Bounds | None = None, command: Command | object | None = _UNSET
               ) -> dict:
    """(3.49) from a priori quantities: ``{"Gamma", "bound", "v_bar", "omega_bar", "Gamma_t0",
    "method"}``. ``Gamma`` of (3.51) (:func:`etsmc.theory.inter_event_gamma`) takes the
    command's supremum over Assumption 2's region, the reference's range and every time of the
    run (the ``exp(-lambda_s t)`` of (3.29) / (3.42) is smallest at ``t = T``): the bound the
    controller contributes (``command.sup`` of :class:`etsmc.conditions.Command`, for the
    proposed laws the term-by-term :func:`etsmc.theory.command_sup`: ``method = "bound"``),
    else a grid estimate (:func:`command_bound`, ``method = "grid"``). ``command`` is the
    controller's contribution, computed from ``sc`` when not given (``None``: none).
    ``Gamma_t0`` is the same with the command at ``t = 0`` only, for comparison."""
    b = b or bounds(sc)
    if command is _UNSET:  # the controller's contribution (etsmc.conditions.CONTRIBUTIONS)
        command = _contribute(sc, "controller", sc.controller, CheckContext.of(b, sc)).command
    if command is not None and command.sup is not None:
        sup, method = command.sup, "bound"
    else:
        sup, method = (lambda t: command_bound(sc, b, t=t)), "grid"
    weight = sc.trigger.weight(sc.surface)
    gam = {}
    for t, name in ((b.T, "Gamma"), (0.0, "Gamma_t0")):
        v_bar, w_bar = sup(t)
        gam[name] = inter_event_gamma(v_m=b.v_m, omega_m=b.omega_m, x_m=b.x_m, y_m=b.y_m,
                                      weight=weight, v_bar=v_bar, omega_bar=w_bar,
                                      d_bar=b.d_bar, d_dot_bar=b.d_dot_bar)
        if name == "Gamma":
            bars = {"v_bar": v_bar, "omega_bar": w_bar}
    return {"Gamma": gam["Gamma"], "bound": sc.trigger.delta / gam["Gamma"], **bars,
            "Gamma_t0": gam["Gamma_t0"], "method": method}


_GUARDED: dict = {}
"""The report of each scenario object guarded so far (:func:`etsmc._memo.per_object`): a
scenario is frozen, so its a priori rows do not change, and running it again costs no check."""


def guarded_report(sc: Scenario) -> Report:
    """:func:`check` of ``sc``, computed once per scenario object (:data:`_GUARDED`)."""
    return per_object(_GUARDED, sc, (), lambda: check(sc))


def guard(sc: Scenario, log: Callable[[str], None] | None = None) -> Report:
    """Evaluate :func:`check` before a run (once per scenario object: :func:`guarded_report`):
    through ``log``, one line per violated condition; without ``log``, one :class:`CheckWarning`
    summarising them (:func:`summary_warning`); :class:`CheckError` under
    ``simulation.on_violation = "error"``."""
    report = guarded_report(sc)
    bad = report.violated
    if bad and sc.simulation.on_violation == "error":
        raise CheckError(f"{sc.name}: {len(bad)} condition(s) violated and "
                         f"simulation.on_violation = 'error': " + "; ".join(r.warning()
                                                                            for r in bad))
    if bad and log is None:
        # attributed to the caller's line outside etsmc, so that Python's registry shows each
        # distinct summary once there (a loop of runs of one scenario warns once)
        warnings.warn(summary_warning(report), stacklevel=_outside_stacklevel())
    for row in bad if log is not None else ():
        log(f"warning: {sc.name}: {row.warning()}")
    return report


def summary_warning(report: Report) -> CheckWarning:
    """One :class:`CheckWarning` for all of ``report``'s violated conditions: a line naming
    their keys and where every row is (``result.diagnostics``, :func:`check`); the report itself
    is its ``report`` attribute."""
    keys = ", ".join(r.key for r in report.violated)
    n = len(report.violated)
    w = CheckWarning(f"{report.scenario}: {n} of the article's conditions violated ({keys}): "
                     "their guarantees do not apply, the run goes on; every row in "
                     "result.diagnostics['violated'] or etsmc.check(scenario) ('etsmc check "
                     "SCENARIO' in a shell)")
    w.report = report
    return w


def _outside_stacklevel() -> int:
    """The ``stacklevel`` of :func:`warnings.warn`, called by its caller, that names the first
    frame outside the etsmc package."""
    import os
    import sys

    package = os.path.dirname(os.path.abspath(__file__)) + os.sep
    frame, level = sys._getframe(2), 2  # 1: the function that calls warnings.warn
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package):
        frame, level = frame.f_back, level + 1
    return level
