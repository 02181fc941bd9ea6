"""The theory calculator: every condition the article states for a scenario's components,
evaluated from a priori bounds of the scenario, never from a simulated run.

:func:`check` returns a :class:`Report` whose rows read ``condition | equation | required |
actual | holds``. ``holds`` is ``True``, ``False`` (violated) or ``None`` (a bound, a premise or a
statement that says nothing here, with the reason in ``actual``). The same report guards every
run (:func:`guard`: one warning summarising the violated conditions, or an error under
``simulation.on_violation = "error"``), and :func:`diagnose` judges a finished run (status
``degraded`` when its tracking or observer visibly broke down; a warning when it left
Assumption 2's region or outran (3.49)'s ``Gamma``).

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
from dataclasses import asdict, dataclass, field

import numpy as np

from etsmc._kernel import python_function
from etsmc._memo import per_object
from etsmc.components.contract import Context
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
from etsmc.functions import alpha_coefficients
from etsmc.plant import posture_error
from etsmc.result import jsonable
from etsmc.surface import sliding_variable
from etsmc.theory import (
    BETA1_BOUND,
    BETA1_READINGS,
    GAMMA_PROOF,
    GAMMA_READINGS,
    adaptive_chi,
    b_bound,
    command_sup,
    controller_settling,
    estimation_rate_bound,
    et_gain_bounds,
    ex_residual_bound,
    inter_event_gamma,
    observer_error_bound,
    observer_settling_time,
    pi_max,
    sat_slope_factor,
)

__all__ = ["CONVERGE_FACTOR", "CONVERGE_FROM", "ESTIMATE_FACTOR", "ESTIMATE_MARGIN", "MAX_GRID",
           "R_RUNAWAY", "Bounds", "CheckError", "CheckWarning", "Diagnostic", "Report", "Row",
           "RunSummary", "adaptive_level", "bounds", "check", "command_bound", "diagnose",
           "ex_residual_bound", "guard", "hold_time", "judge", "observed_gamma", "region",
           "region_exit", "summarize_run", "zeno_bound"]

MAX_GRID = 2_000_000
"""Largest number of samples of the reference signals used for Assumption 1's bounds."""


class CheckError(ScenarioError):
    """A scenario refused because a condition is violated and ``on_violation = "error"``."""


class CheckWarning(UserWarning):
    """A violated condition of the theory checks (the run goes on)."""


@dataclass(frozen=True)
class Row:
    """One condition of the article, evaluated for a scenario."""

    key: str
    """Stable identifier, e.g. ``"assumption1.g"``."""
    condition: str
    equation: str
    required: str
    actual: str
    holds: bool | None
    consequence: str = ""
    """What to expect when it is violated."""
    values: dict = field(default_factory=dict)
    """The numbers behind ``required`` and ``actual`` (JSON-safe)."""

    def __post_init__(self):
        if self.holds is not None:  # a NumPy bool would escape ``holds is False``
            object.__setattr__(self, "holds", bool(self.holds))

    @property
    def readings(self) -> dict[str, bool]:
        """The verdict under each reading of the article (``{}`` for a row that depends on
        none); ``holds`` is the verdict under :attr:`reading`, the default."""
        return self.values.get("readings", {})

    @property
    def reading(self) -> str | None:
        """The default reading (``None`` for a row that depends on none)."""
        return self.values.get("reading")

    def holds_text(self) -> str:
        """``yes``, ``NO`` or ``-``, and for a row that depends on a reading the readings whose
        verdict differs from the default's (or that every reading agrees)."""
        word = {True: "yes", False: "NO", None: "-"}
        if not self.readings:
            return word[self.holds]
        differ = [f"{k}: {word[v]}" for k, v in self.readings.items() if v != self.holds]
        return (f"{word[self.holds]} ({'; '.join(differ)})" if differ
                else f"{word[self.holds]} (every reading)")

    def warning(self) -> str:
        """The one-line warning of a violated condition."""
        eq = self.equation if self.equation.startswith("(") else f"({self.equation})"
        how = f" (reading {self.reading}; {self.holds_text()})" if self.readings else ""
        return (f"{self.condition} {eq} violated{how}: required {self.required}, "
                f"actual {self.actual}" + (f": {self.consequence}" if self.consequence else ""))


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
        fmt = lambda cells: " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True))
        lines = [fmt(head), "-+-".join("-" * w for w in widths), *map(fmt, body)]
        n = len(self.violated)
        lines.append(f"\n{self.scenario}: {n} condition{'s' * (n != 1)} violated"
                     + ("" if not n else ": " + ", ".join(r.key for r in self.violated)))
        return "\n".join(lines)


@dataclass(frozen=True)
class Bounds:
    """A priori bounds of a scenario (module docstring)."""

    T: float
    dt: float
    v_m: float
    omega_m: float
    g: float
    t_g: float
    """A time at which ``|omega_r|`` is smallest."""
    omega_dot_m: float
    x_m: float
    y_m: float
    d_bar: np.ndarray
    d_dot_bar: np.ndarray
    b_bar: float
    delta_bar: np.ndarray
    E0: np.ndarray
    s0: np.ndarray


def _g(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.4g}"


def region(surf, omega_m: float, E0, d_bar) -> tuple[float, float, float, np.ndarray]:
    """``(x_m, y_m, b_bar, Delta_bar)``: Assumption 2's region from the initial error ``E0``
    (module docstring), ``b_bar`` of (A.18) and the bound of ``Delta = B d`` (Remark 3)."""
    x_m = max(abs(E0[0]), ex_residual_bound(surf, omega_m))
    y_m = max(abs(E0[1]), surf.xi)
    b_bar = b_bound(surf, omega_m, x_m, y_m)
    with np.errstate(invalid="ignore"):  # an infinite b_bar times a zero disturbance
        delta_bar = np.array([d_bar[0] + b_bar * d_bar[1], d_bar[1]])
    return x_m, y_m, b_bar, delta_bar


def adaptive_level(obs, delta_bar) -> np.ndarray:
    """``r_bar_i = Delta_bar_i / mu_3i + epsilon_i`` (at least ``r_0i + rho_0i``): the level the
    adaptive gain (3.23) tends to with ``u_eq = Delta`` (Theorem 2)."""
    r0 = np.asarray(obs.r0) + np.asarray(obs.rho0)
    return np.maximum(np.asarray(delta_bar) / np.asarray(obs.mu3) + np.asarray(obs.epsilon), r0)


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
    """Every condition the article states for ``sc``'s components (module docstring)."""
    b = bounds(sc)
    rows: list[Row] = []
    rows += _assumptions(sc, b)
    res, r_bar = _observer_rows(sc, b, rows)
    _controller_rows(sc, b, res, rows)
    _trigger_rows(sc, b, res, rows)
    _discrete_rows(sc, b, r_bar, rows)
    _actuator_rows(sc, b, rows)
    rows += _component_rows(sc, b)
    bd = {k: v for k, v in asdict(b).items()}
    bd["gamma"] = None if res is None else res[next(iter(res))][1]
    bd["r_bar"] = r_bar
    return Report(sc.name, rows, bd)


def _verdict(verdicts: dict[str, bool]) -> tuple[bool, dict]:
    """``holds`` (the first, default, reading's verdict) and the ``values`` entries that name
    every reading; a single entry is no reading (``{}``)."""
    first = next(iter(verdicts))
    if len(verdicts) == 1:
        return bool(verdicts[first]), {}
    return bool(verdicts[first]), {"readings": {k: bool(v) for k, v in verdicts.items()},
                                   "reading": first}


def _pairs(by: dict[str, np.ndarray], fmt=_g) -> str:
    """``(a, b)`` of the default reading, and ``[other: (c, d)]`` for each other reading."""
    items = [(k, f"({fmt(v[0])}, {fmt(v[1])})") for k, v in by.items()]
    head = items[0][1]
    return head + "".join(f" [{k}: {v}]" for k, v in items[1:]) if len(items) > 1 else head


def _assumptions(sc: Scenario, b: Bounds) -> list[Row]:
    rows = [Row("assumption1.g", "Assumption 1: omega_r bounded away from zero",
                "Assumption 1", "g = inf |omega_r| > 0 over [0, T]",
                f"inf |omega_r| = {_g(b.g)} rad/s (near t = {b.t_g:.4g} s)", b.g > 0.0,
                "E_y is not controlled while omega_r = 0 (surface (3.1) loses E_y); "
                "T_rs (3.41) is undefined; expect E_y to stay near its value then",
                {"g": b.g, "t": b.t_g})]
    rows.append(Row("assumption1.bounds", "Assumption 1: reference bounds", "Assumption 1",
                    "|v_r| <= v_m, |omega_r| <= omega_m, |omega_r'| <= omega_dot_m",
                    f"v_m = {_g(b.v_m)} m/s, omega_m = {_g(b.omega_m)} rad/s, omega_dot_m = "
                    f"{_g(b.omega_dot_m)} rad/s^2", None,
                    values={"v_m": b.v_m, "omega_m": b.omega_m, "omega_dot_m": b.omega_dot_m}))
    rows.append(Row("assumption2.region", "Assumption 2: error region Omega_E (premise)",
                    "Assumption 2", "|E_x| < x_m, |E_y| < y_m, |E_theta| <= pi for all t",
                    f"x_m = {_g(b.x_m)} m, y_m = {_g(b.y_m)} m (from E(0) = "
                    f"({b.E0[0]:.3g}, {b.E0[1]:.3g}, {b.E0[2]:.3g}) and Remark 8's set); "
                    "assumed, not checkable before a run", None,
                    values={"x_m": b.x_m, "y_m": b.y_m}))
    rows.append(Row("assumption3.bounds", "Assumption 3: disturbance bounds", "(2.12)",
                    "|d_i| < delta_1i, |d_i'| < delta_2i", f"delta_1 = ({_g(b.d_bar[0])}, "
                    f"{_g(b.d_bar[1])}), delta_2 = ({_g(b.d_dot_bar[0])}, {_g(b.d_dot_bar[1])})",
                    None, values={"delta_1": b.d_bar, "delta_2": b.d_dot_bar}))
    return rows


def _observer_rows(sc: Scenario, b: Bounds, rows: list[Row]):
    """Theorems 1 and 2 for the adaptive observer; returns ``(res, r_bar)`` with ``res`` the
    estimation bounds ``{reading: (Gamma, gamma)}`` (the default reading first, one entry where
    nothing depends on a reading; ``None`` where no a priori bound exists)."""
    from etsmc.observers import AdaptiveObserver, NullObserver

    obs, surf = sc.observer, sc.surface
    if isinstance(obs, NullObserver):
        gamma = b.delta_bar.copy()
        rows.append(Row("theorem1.none", "No observer: estimation error = Delta", "Remark 3",
                        "-", f"gamma = Delta_bar = ({_g(gamma[0])}, {_g(gamma[1])})", None,
                        values={"gamma": gamma}))
        return {"-": (gamma, gamma)}, None
    if not isinstance(obs, AdaptiveObserver):
        rows.append(Row("theorem1.other", f"Observer {obs.name}: no a priori residual set",
                        "Theorem 1", "-", "the article states Theorem 1 for the adaptive "
                        "observer (3.6) only; conditions needing gamma are not evaluated", None))
        return None, None
    a1, _, a3, _, _ = alpha_coefficients(surf.xi, surf.alpha3)
    r_bar = adaptive_level(obs, b.delta_bar)
    q = b.delta_bar + np.asarray(obs.kappa2) + r_bar
    need = np.maximum(q / a1, q / a3)
    ok = bool(np.all(np.asarray(obs.kappa1) > need))
    rows.append(Row("theorem1.kappa1", "Theorem 1: observer gain", "Theorem 1",
                    f"kappa_1i > max(Q_i / alpha_1, Q_i / alpha_3) = ({_g(need[0])}, "
                    f"{_g(need[1])})", f"kappa_1 = ({obs.kappa1[0]:g}, {obs.kappa1[1]:g})", ok,
                    "a sufficient condition: Theorem 1's convergence guarantee and T_obs do not "
                    "apply (the observer may still converge)",
                    {"required": need, "actual": list(obs.kappa1), "Q": q, "r_bar": r_bar}))
    sigma0 = np.zeros(2) if obs.s_hat0 == "measured" else b.s0
    t_obs = observer_settling_time(obs, surf, q, sigma0, sigma0)
    rows.append(Row("theorem1.T_obs", "Theorem 1: observer settling time", "(3.8)",
                    "T_obs defined (Theorem 1's condition holds)",
                    f"T_obs <= {_g(t_obs)} s" if math.isfinite(t_obs) else
                    "undefined (kappa_1 condition fails)", None, values={"T_obs": t_obs}))
    res = {}
    for reading in GAMMA_READINGS:  # the proof's (3.20) first: the default
        big = estimation_rate_bound(surf, obs, q if reading == GAMMA_PROOF else None)
        res[reading] = (big, observer_error_bound(surf, obs, b.b_bar, q if reading ==
                                                  GAMMA_PROOF else None))
    gamma_by = {k: v[1] for k, v in res.items()}
    big_by = {k: v[0] for k, v in res.items()}
    rows.append(Row("theorem1.gamma", "Theorem 1: residual set of the estimation error",
                    "Theorem 1, (3.20)-(3.21)", "-",
                    f"gamma = {_pairs(gamma_by)}, Gamma = {_pairs(big_by)}, b_bar = "
                    f"{_g(b.b_bar)}", None,
                    values={"gamma": res[GAMMA_PROOF][1], "Gamma": res[GAMMA_PROOF][0],
                            "b_bar": b.b_bar, "reading": GAMMA_PROOF,
                            "by_reading": {k: {"Gamma": v[0], "gamma": v[1]}
                                           for k, v in res.items()}}))
    chi = adaptive_chi(surf, obs, b.d_dot_bar)
    eps = np.asarray(obs.epsilon)
    rows.append(Row("theorem2.chi", "Theorem 2: the adaptive gain settles within epsilon_i / 2",
                    "(3.26)", f"epsilon_i > 2 chi_i = ({_g(2 * chi[0])}, {_g(2 * chi[1])}), "
                    "f(chi_i) = delta_2i / (mu_2i mu_3i)",
                    f"epsilon = ({eps[0]:g}, {eps[1]:g})", bool(np.all(eps > 2.0 * chi)),
                    "Theorem 2's premise: r_i > |Delta_i| (3.27) is not established, nor "
                    "Theorem 1's r_i > Delta_bar_i; raise epsilon_i, mu_2i or mu_3i",
                    {"required": 2.0 * chi, "actual": eps, "chi": chi}))
    return res, r_bar


SECTIONS = ("reference", "observer", "controller", "trigger", "sensor", "actuator", "plant")
"""The component sections whose records may contribute rows (``conditions(bounds)``)."""


def _component_rows(sc: Scenario, b: Bounds) -> list[Row]:
    """The rows each component contributes through its optional ``conditions(bounds)`` (the
    contract of :mod:`etsmc.components`): a registered kind's own theory joins the report, the
    run guard and the tuning constraints. A component whose ``conditions`` does not return rows
    is refused in one line naming it."""
    out: list[Row] = []
    for section in SECTIONS:
        record = getattr(sc, section)
        conditions = getattr(record, "conditions", None)
        if not callable(conditions):
            continue
        try:
            found = list(conditions(b))
        except Exception as exc:  # a plug-in's bug: say whose, in one line
            raise ScenarioError(f"{sc.name}: {section} kind {record.kind!r}: conditions(bounds) "
                                f"raised {type(exc).__name__}: {exc}") from None
        bad = [r for r in found if not isinstance(r, Row)]
        if bad:
            raise ScenarioError(f"{sc.name}: {section} kind {record.kind!r}: conditions(bounds) "
                                f"must return etsmc.checks.Row records, got "
                                f"{type(bad[0]).__name__}")
        out += found
    return out


def _switching_gains(ctrl, x_m: float) -> np.ndarray:
    """``(beta_1, beta_2)`` that Theorem 3's conditions see: (3.29)'s gains, or (3.42)'s
    smallest ``beta_1 = |E_x_k| + beta_3 = beta_3`` (at ``E_x_k = 0``) with ``x_m = 0``, its
    largest ``x_m + beta_3`` with ``x_m`` the bound of ``|E_x_k|``."""
    if ctrl.name == "proposed":
        return np.array([ctrl.beta1, ctrl.beta2])
    return np.array([ctrl.beta3 + x_m, ctrl.beta2])


def _controller_rows(sc: Scenario, b: Bounds, res, rows: list[Row]) -> None:
    ctrl, surf = sc.controller, sc.surface
    if ctrl.name not in ("proposed", "proposed_et"):
        if callable(getattr(ctrl, "conditions", None)):
            return  # its own rows (_component_rows)
        rows.append(Row(f"controller.{ctrl.name}", f"Controller {ctrl.name}: no conditions",
                        "-", "-", "the article states no conditions for this baseline", None))
        return
    beta = _switching_gains(ctrl, 0.0)
    x_res = ex_residual_bound(surf, b.omega_m)
    rows.append(Row("remark8", "Remark 8: residual set of the tracking error", "Remark 8", "-",
                    f"|E_x| < {_g(x_res)} m, |E_y| < xi = {surf.xi:g} after T_c", None,
                    values={"x": x_res, "y": surf.xi}))
    if res is None:
        return
    et = " (beta_1 = |E_x_k| + beta_3 >= beta_3)" if ctrl.name == "proposed_et" else ""
    holds, rd = _verdict({k: bool(np.all(beta > v[0])) for k, v in res.items()})
    big = res[next(iter(res))][0]
    rows.append(Row("theorem3.beta", "(3.29): beta_i > Gamma_i", "(3.29)",
                    f"beta_i > Gamma_i = {_pairs({k: v[0] for k, v in res.items()})}",
                    f"beta = ({beta[0]:g}, {beta[1]:g}){et}", holds,
                    "the switching gain does not dominate the observer's error bound",
                    {"required": big, "actual": beta, **rd}))
    cbs = {k: controller_settling(surf, tuple(beta), ctrl.k, v[1], b.s0, float(b.E0[1]),
                                  b.g if b.g > 0.0 else 1.0)  # T_rs replaced below when g = 0
           for k, v in res.items()}
    cb = cbs[next(iter(cbs))]
    holds, rd = _verdict({k: v.applies for k, v in cbs.items()})
    rows.append(Row("theorem3.K1", "Theorem 3: K_1 = sqrt(2) min(beta_i - gamma_i) > 0",
                    "(3.32)", f"beta_i > gamma_i = {_pairs({k: v[1] for k, v in res.items()})}",
                    f"beta = ({beta[0]:g}, {beta[1]:g}){et}, K_1 = {_g(cb.K1)}", holds,
                    "a sufficient condition: the reaching-time bound T_rc (3.33) does not apply "
                    "(the loop may still converge)",
                    {"K1": cb.K1, "gamma": res[next(iter(res))][1], **rd,
                     **({"K1_by_reading": {k: v.K1 for k, v in cbs.items()}} if rd else {})}))
    t_rc = {k: v.T_rc for k, v in cbs.items()}
    text = "; ".join(f"{k}: " + (f"T_rc <= {_g(v)} s" if math.isfinite(v) else
                                 "undefined (K_1 <= 0)") for k, v in t_rc.items())
    rows.append(Row("theorem3.T_rc", "Theorem 3: reaching time", "(3.33)", "K_1 > 0",
                    text if len(t_rc) > 1 else text.partition(": ")[2], None,
                    values={"T_rc": cb.T_rc, **({"T_rc_by_reading": t_rc} if rd else {})}))
    t_rs = cb.T_rs if b.g > 0.0 else math.inf
    rows.append(Row("theorem3.T_rs", "Theorem 3: sliding time", "(3.41)", "g > 0",
                    f"T_rs <= {_g(t_rs)} s (g = {_g(b.g)})" if b.g > 0 else
                    "undefined (g = 0, Assumption 1)", None, values={"T_rs": t_rs}))
    if ctrl.switching != "sign":
        rows.append(Row("theorem3.switching", "Theorems 3-4 are stated for sign(s)", "(3.29)",
                        "sign", f"{ctrl.switching} of width {ctrl.switching_width:g}: "
                        "convergence to a layer around s = 0 (deviation D2)", None))


def _trigger_rows(sc: Scenario, b: Bounds, res, rows: list[Row]) -> None:
    trig, ctrl = sc.trigger, sc.controller
    if trig.name != "article":
        return
    ok = trig.omega_m >= b.omega_m
    rows.append(Row("trigger.omega_m", "(3.43): weight uses omega_m >= sup |omega_r|", "(3.43)",
                    f"trigger.omega_m >= {_g(b.omega_m)} rad/s", f"omega_m = {trig.omega_m:g}",
                    ok, "the weight of E_y in (3.43) is smaller than Theorem 4 assumes",
                    {"required": b.omega_m, "actual": trig.omega_m}))
    if ctrl.name == "proposed_et" and res is not None and b.omega_m <= 0.0:
        rows.append(Row("theorem4.undefined", "Theorem 4: gain conditions", "(3.45)",
                        "omega_m > 0", "omega_m = 0: (3.45) divides by omega_m, its bounds are "
                        "undefined (Assumption 1 fails)", None))
    elif ctrl.name == "proposed_et" and res is not None:
        _theorem4_rows(sc, b, res, rows)
    z = zeno_bound(sc, b)
    informative = z["bound"] >= sc.simulation.dt
    how = ("upper bound over the region" if z["method"] == "bound"
           else "grid estimate, not a bound: Theorem 5 is stated for (3.42)")
    rows.append(Row("theorem5.zeno", "Theorem 5: inter-event lower bound", "(3.49)",
                    f"delta / Gamma >= dt = {sc.simulation.dt:g} s to say anything here",
                    f"delta / Gamma = {z['bound']:.3g} s (a priori Gamma = {z['Gamma']:.4g}, "
                    f"{how}, command over t in [0, {b.T:g}] s; at t = 0 only: "
                    f"{z['Gamma_t0']:.4g})"
                    + ("" if informative else ": below one step, the bound says nothing about "
                       "this discretisation"),
                    (True if informative else None) if z["method"] == "bound" else None,
                    values=z))


def _theorem4_rows(sc: Scenario, b: Bounds, res, rows: list[Row]) -> None:
    """(3.45) under each reading of Theorem 1's ``Gamma`` and of ``beta_1``'s ``beta_3``."""
    trig, ctrl, surf = sc.trigger, sc.controller, sc.surface
    ends = {}  # {(gamma reading, |E_x_k|): ETGainBounds}
    for g_read, (_, gam) in res.items():
        for ex_k in (0.0, b.x_m):
            ends[g_read, ex_k] = et_gain_bounds(
                surf, v_m=b.v_m, omega_m=b.omega_m, omega_dot_m=b.omega_dot_m, x_m=b.x_m,
                y_m=b.y_m, k_s=ctrl.k_s, delta=trig.delta, gamma1=float(gam[0]),
                gamma2=float(gam[1]), ex_k=ex_k, beta1=ex_k + ctrl.beta3, beta2=ctrl.beta2,
                beta3=ctrl.beta3)
    first = next(iter(res))
    # (3.42)'s beta_1 = |E_x_k| + beta_3 and (3.45)'s bound {...} delta + beta_3 (reading A) are
    # both affine in |E_x_k|: they meet only where |E_x_k| >= A delta / (1 - slope)
    slope = (ends[first, b.x_m].beta1_min - ends[first, 0.0].beta1_min) / b.x_m
    e_star = ((ends[first, 0.0].beta1_min - ctrl.beta3) / (1.0 - slope) if slope < 1.0
              else math.inf)
    why = (f"under reading A (beta_1 = |E_x_k| + beta_3 against {{...}} delta + the same "
           f"beta_3) the condition holds only for |E_x_k| >= {_g(e_star)} m, whatever beta_3; "
           "under reading B (the proof's Case 1) raise beta_3 above its bound by {...} delta: "
           "Theorem 4's stability guarantee does not apply")
    for ex_k in (0.0, b.x_m):
        req = {}
        verdicts = {}
        for g_read in res:
            eb = ends[g_read, ex_k]
            for b_read in BETA1_READINGS:  # "B" first: the default
                need = eb.beta1_min_B if b_read == BETA1_BOUND else eb.beta1_min
                key = f"{g_read}, {b_read}" if len(res) > 1 else b_read
                req[key] = need
                verdicts[key] = ex_k + ctrl.beta3 >= need
        holds, rd = _verdict(verdicts)
        default = next(iter(req))
        others = "".join(f" [{k}: {_g(v)}]" for k, v in list(req.items())[1:])
        rows.append(Row(f"theorem4.beta1.{'0' if ex_k == 0 else 'x_m'}",
                        f"Theorem 4: beta_1 at |E_x_k| = {ex_k:.3g}", "(3.45)",
                        f"beta_1 >= {_g(req[default])}{others}",
                        f"beta_1 = |E_x_k| + beta_3 = {ex_k + ctrl.beta3:.4g}", holds, why,
                        {"required": req[default], "actual": ex_k + ctrl.beta3,
                         "E_x_min": e_star, "required_by_reading": req, **rd}))
    for name, attr, gain in (("beta2", "beta2_min", ctrl.beta2), ("beta3", "beta3_min",
                                                                    ctrl.beta3)):
        req = {g_read: getattr(ends[g_read, 0.0], attr) for g_read in res}
        holds, rd = _verdict({k: gain >= v for k, v in req.items()})
        others = "".join(f" [{k}: {_g(v)}]" for k, v in list(req.items())[1:])
        rows.append(Row(f"theorem4.{name}", f"Theorem 4: {name.replace('beta', 'beta_')}",
                        "(3.45)", f"{name.replace('beta', 'beta_')} >= {_g(req[first])}"
                        f"{others}", f"{name.replace('beta', 'beta_')} = {gain:g}", holds,
                        "a sufficient condition: Theorem 4's stability guarantee does not apply",
                        {"required": req[first], "actual": gain,
                         **({"required_by_reading": req} if rd else {}), **rd}))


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


def zeno_bound(sc: Scenario, b: Bounds | None = None) -> dict:
    """(3.49) from a priori quantities: ``{"Gamma", "bound", "v_bar", "omega_bar", "Gamma_t0",
    "method"}``. ``Gamma`` of (3.51) (:func:`etsmc.theory.inter_event_gamma`) takes the
    command's supremum over Assumption 2's region, the reference's range and every time of the
    run (the ``exp(-lambda_s t)`` of (3.29) / (3.42) is smallest at ``t = T``): for the proposed
    law the term-by-term bound :func:`etsmc.theory.command_sup` (``method = "bound"``), for
    another controller a grid estimate (:func:`command_bound`, ``method = "grid"``).
    ``Gamma_t0`` is the same with the command at ``t = 0`` only, for comparison."""
    b = b or bounds(sc)
    ctrl = sc.controller
    if ctrl.name in ("proposed", "proposed_et"):
        beta = _switching_gains(ctrl, b.x_m)
        sup = lambda t: command_sup(
            sc.surface, beta1=float(beta[0]), beta2=float(beta[1]), k=ctrl.k, k_s=ctrl.k_s,
            lam_s=ctrl.lam_s, t=t, v_m=b.v_m, omega_m=b.omega_m,
            omega_dot_m=b.omega_dot_m, x_m=b.x_m, y_m=b.y_m, d_hat_bar=b.d_bar)
        method = "bound"
    else:
        sup = lambda t: command_bound(sc, b, t=t)
        method = "grid"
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


def hold_time(trig, dt: float) -> tuple[float, str]:
    """How long the engine holds a command, s, and in words: the period (rounded to whole
    steps) for periodic sampling, one step otherwise; an event-triggered command is held from
    one event to the next, at least one step (no a priori longest hold)."""
    steps = getattr(trig, "hold_steps", None)
    if steps is not None:
        n = steps(dt)
        return n * dt, f"h = the period, {n} step{'s' * (n != 1)} = {n * dt:g} s"
    if trig.name == "every_step":
        return dt, f"h = dt = {dt:g} s"
    return dt, (f"h >= dt = {dt:g} s (held until the next event: the row is necessary, not "
                "sufficient)")


def _discrete_rows(sc: Scenario, b: Bounds, r_bar, rows: list[Row]) -> None:
    """Conditions of the sampled loop found by this project (not in the article)."""
    from etsmc.observers import AdaptiveObserver

    dt, obs, ctrl = sc.simulation.dt, sc.observer, sc.controller
    if isinstance(obs, AdaptiveObserver) and r_bar is not None:
        # the forward-Euler maps of sigma and e (3.6)-(3.7) contract where their largest slopes
        # times the step stay below 2: sat's largest slope is not its slope at 0
        slope0 = obs.sat_k / (2.0 * obs.sat_iota**2)
        slope = slope0 * sat_slope_factor(obs.sat_k, obs.sat_iota)
        lhs = dt * (np.asarray(obs.kappa2) + r_bar) * slope
        lhs_e = dt * np.asarray(obs.kappa1) * pi_max(sc.surface)
        rows.append(Row("discrete.observer_euler", "Forward-Euler observer step is stable",
                        "sampled (3.6)", "dt (kappa_2i + r_i) max sat' < 2 and "
                        "dt kappa_1i max Psi' < 2",
                        f"({lhs[0]:.3g}, {lhs[1]:.3g}) with r_i = r_bar_i = ({_g(r_bar[0])}, "
                        f"{_g(r_bar[1])}), max sat' = {slope:.4g} ({slope / slope0:.3g} x "
                        f"k / (2 iota^2)); ({lhs_e[0]:.3g}, {lhs_e[1]:.3g})",
                        bool(np.all(lhs < 2.0) and np.all(lhs_e < 2.0)),
                        "the sampled observer may oscillate or diverge; reduce dt, the slope of "
                        "sat (k, iota), kappa_2 or kappa_1",
                        {"actual": lhs, "actual_e": lhs_e, "sat_slope_max": slope,
                         "sat_slope_0": slope0}))
    if ctrl.name not in ("proposed", "proposed_et"):
        return
    h, said = hold_time(sc.trigger, dt)
    beta = _switching_gains(ctrl, b.x_m)
    if ctrl.switching == "sign":
        amp = beta * h / 2.0
        rows.append(Row("discrete.sign", "Literal sign under a held command", "sampled (3.29)",
                        "a continuous switching function", "sign: the command switches every "
                        f"sample, s chatters with amplitude about beta h / 2 = ({amp[0]:.3g}, "
                        f"{amp[1]:.3g}), {said}", False, "expect chattering of the command and "
                        "of s (deviation D2)", {"amplitude": amp, "hold": h}))
        return
    g_end = beta / ctrl.switching_width + ctrl.k + ctrl.k_s**2 * math.exp(ctrl.lam_s * b.T)
    lhs = g_end * h
    ok = bool(np.all(lhs < 2.0))
    base = beta / ctrl.switching_width + ctrl.k  # g without the k_s term
    arg = (2.0 / h - base) / ctrl.k_s**2  # g(t) h = 2 where exp(lambda_s t) = arg
    cross = [0.0 if a <= 1.0 else (math.log(a) / ctrl.lam_s if ctrl.lam_s > 0 else math.inf)
             for a in arg]
    rows.append(Row("discrete.boundary_layer", "Boundary layer stable under sampling",
                    "sampled (3.29)", "g h < 2 up to t = T, g = beta_i / width + k + k_s^2 "
                    "exp(lambda_s t), h the hold", f"g h = ({lhs[0]:.3g}, {lhs[1]:.3g}) at "
                    f"t = {b.T:g} s, {said}", ok,
                    f"the loop chatters inside the layer from about t = {min(cross):.3g} s",
                    {"actual": lhs, "t_cross": cross, "hold": h}))


def _actuator_rows(sc: Scenario, b: Bounds, rows: list[Row]) -> None:
    """The reference against the robot's wheel-speed limit (beyond the article); the velocity
    limits are checked when the scenario is loaded (a path beyond them is refused)."""
    act = sc.actuator
    if getattr(act, "wheel_speed_max", None) is None:
        return
    need = (b.v_m + b.omega_m * act.track_width / 2.0) / act.wheel_radius
    rows.append(Row("actuator.wheel_speed", "The reference within the wheel-speed limit",
                    "actuator", f"(v_m + omega_m L / 2) / r <= wheel_speed_max = "
                    f"{act.wheel_speed_max:g} rad/s", f"{need:.4g} rad/s",
                    need <= act.wheel_speed_max, "the reference alone asks more than the wheels "
                    "give: expect saturation along the path and a tracking error that stays",
                    {"required": act.wheel_speed_max, "actual": need}))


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
