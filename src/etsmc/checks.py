"""The theory calculator: every condition the article states for a scenario's components,
evaluated from a priori bounds of the scenario, never from a simulated run.

:func:`check` returns a :class:`Report` whose rows read ``condition | equation | required |
actual | holds``. ``holds`` is ``True``, ``False`` (violated) or ``None`` (a bound, a premise or a
statement that says nothing here, with the reason in ``actual``). The same report guards every
run (:func:`guard`: one warning summarising the violated conditions, or an error under
``simulation.on_violation = "error"``), and :func:`diagnose` judges a finished run (status
``degraded`` when its tracking or observer visibly broke down).

A priori bounds (:class:`Bounds`), all from the scenario file:

- Assumption 1: ``v_m = sup |v_r|``, ``omega_m = sup |omega_r|``, ``g = inf |omega_r|`` and
  ``omega_dot_m = sup |omega_r'|`` over ``[0, T]``, from the reference signals sampled on a grid of
  step ``h`` and widened by the derivative bound times ``h / 2`` (so they are bounds, not samples);
- Assumption 2: the article prescribes a region ``Omega_E`` but gives no ``x_m``, ``y_m``. etsmc
  takes the smallest region that holds the initial error and Remark 8's residual set:
  ``x_m = max(|E_x(0)|, lambda omega_m f_2(xi))``, ``y_m = max(|E_y(0)|, xi)``. This is a premise
  (the theorems assume the error stays there), not something a check can establish;
- Assumption 3: ``delta_1i = sup |d_i|``, ``delta_2i = sup |d_i'|`` (sums of amplitudes);
- ``b_bar`` of (A.18), ``Delta_bar_i`` from ``Delta = B d`` (Remark 3), and the level the adaptive
  gain tends to, ``r_bar_i = Delta_bar_i / mu_3i + epsilon_i`` (the zero of (3.23)'s ``zeta``
  with ``u_eq = Delta``, Theorem 2).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from etsmc._kernel import python_function
from etsmc.config import Scenario, ScenarioError
from etsmc.functions import alpha_coefficients
from etsmc.plant import posture_error
from etsmc.result import jsonable
from etsmc.surface import sliding_variable
from etsmc.theory import (
    b_bound,
    controller_settling,
    et_gain_bounds,
    ex_residual_bound,
    f2_at_xi,
    inter_event_gamma,
    observer_error_bound,
    observer_settling_time,
)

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

    def warning(self) -> str:
        """The one-line warning of a violated condition."""
        eq = self.equation if self.equation.startswith("(") else f"({self.equation})"
        return (f"{self.condition} {eq} violated: required {self.required}, "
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
        body = [(r.condition, r.equation, r.required, r.actual,
                 {True: "yes", False: "NO", None: "-"}[r.holds]) for r in self.rows]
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
    gamma, Gamma, r_bar = _observer_rows(sc, b, rows)
    _controller_rows(sc, b, gamma, Gamma, rows)
    _trigger_rows(sc, b, gamma, rows)
    _discrete_rows(sc, b, r_bar, rows)
    _actuator_rows(sc, b, rows)
    bd = {k: v for k, v in asdict(b).items()}
    bd["gamma"] = gamma
    bd["r_bar"] = r_bar
    return Report(sc.name, rows, bd)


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
    """Theorem 1 for the adaptive observer; returns ``(gamma, Gamma, r_bar)`` (``gamma`` the
    residual set of the estimation error, or ``None`` where no a priori one exists)."""
    from etsmc.observers import AdaptiveObserver, NullObserver

    obs, surf = sc.observer, sc.surface
    if isinstance(obs, NullObserver):
        gamma = b.delta_bar.copy()
        rows.append(Row("theorem1.none", "No observer: estimation error = Delta", "Remark 3",
                        "-", f"gamma = Delta_bar = ({_g(gamma[0])}, {_g(gamma[1])})", None,
                        values={"gamma": gamma}))
        return gamma, gamma, None
    if not isinstance(obs, AdaptiveObserver):
        rows.append(Row("theorem1.other", f"Observer {obs.name}: no a priori residual set",
                        "Theorem 1", "-", "the article states Theorem 1 for the adaptive "
                        "observer (3.6) only; conditions needing gamma are not evaluated", None))
        return None, None, None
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
    gamma = observer_error_bound(surf, obs, b.b_bar)
    Gamma = np.asarray(obs.kappa1) * f2_at_xi(surf)
    rows.append(Row("theorem1.gamma", "Theorem 1: residual set of the estimation error",
                    "Theorem 1", "-", f"gamma = ({_g(gamma[0])}, {_g(gamma[1])}), Gamma = "
                    f"({_g(Gamma[0])}, {_g(Gamma[1])}), b_bar = {_g(b.b_bar)}", None,
                    values={"gamma": gamma, "Gamma": Gamma, "b_bar": b.b_bar}))
    return gamma, Gamma, r_bar


def _controller_rows(sc: Scenario, b: Bounds, gamma, Gamma, rows: list[Row]) -> None:
    ctrl, surf = sc.controller, sc.surface
    if ctrl.name not in ("proposed", "proposed_et"):
        rows.append(Row(f"controller.{ctrl.name}", f"Controller {ctrl.name}: no conditions",
                        "-", "-", "the article states no conditions for this baseline", None))
        return
    beta = (np.array(ctrl.beta) if ctrl.name == "proposed"
            else np.array([ctrl.beta3, ctrl.beta2]))  # (3.42): beta_1 >= beta_3
    x_res = ex_residual_bound(surf, b.omega_m)
    rows.append(Row("remark8", "Remark 8: residual set of the tracking error", "Remark 8", "-",
                    f"|E_x| < {_g(x_res)} m, |E_y| < xi = {surf.xi:g} after T_c", None,
                    values={"x": x_res, "y": surf.xi}))
    if gamma is None:
        return
    if Gamma is not None and ctrl.name == "proposed":
        ok = bool(np.all(beta > Gamma))
        rows.append(Row("theorem3.beta", "(3.29): beta_i > Gamma_i", "(3.29)",
                        f"beta_i > Gamma_i = ({_g(Gamma[0])}, {_g(Gamma[1])})",
                        f"beta = ({beta[0]:g}, {beta[1]:g})", ok,
                        "the switching gain does not dominate the observer's error bound",
                        {"required": Gamma, "actual": beta}))
    cb = controller_settling(surf, tuple(beta), ctrl.k, gamma, b.s0, float(b.E0[1]),
                             b.g if b.g > 0.0 else 1.0)  # T_rs replaced below when g = 0
    rows.append(Row("theorem3.K1", "Theorem 3: K_1 = sqrt(2) min(beta_i - gamma_i) > 0",
                    "(3.32)", f"beta_i > gamma_i = ({_g(gamma[0])}, {_g(gamma[1])})",
                    f"beta = ({beta[0]:g}, {beta[1]:g}), K_1 = {_g(cb.K1)}", cb.applies,
                    "a sufficient condition: the reaching-time bound T_rc (3.33) does not apply "
                    "(the loop may still converge)", {"K1": cb.K1, "gamma": gamma}))
    rows.append(Row("theorem3.T_rc", "Theorem 3: reaching time", "(3.33)", "K_1 > 0",
                    f"T_rc <= {_g(cb.T_rc)} s" if cb.applies else "undefined (K_1 <= 0)", None,
                    values={"T_rc": cb.T_rc}))
    t_rs = cb.T_rs if b.g > 0.0 else math.inf
    rows.append(Row("theorem3.T_rs", "Theorem 3: sliding time", "(3.41)", "g > 0",
                    f"T_rs <= {_g(t_rs)} s (g = {_g(b.g)})" if b.g > 0 else
                    "undefined (g = 0, Assumption 1)", None, values={"T_rs": t_rs}))
    if ctrl.switching != "sign":
        rows.append(Row("theorem3.switching", "Theorems 3-4 are stated for sign(s)", "(3.29)",
                        "sign", f"{ctrl.switching} of width {ctrl.switching_width:g}: "
                        "convergence to a layer around s = 0 (deviation D2)", None))


def _trigger_rows(sc: Scenario, b: Bounds, gamma, rows: list[Row]) -> None:
    trig, ctrl, surf = sc.trigger, sc.controller, sc.surface
    if trig.name != "article":
        return
    ok = trig.omega_m >= b.omega_m
    rows.append(Row("trigger.omega_m", "(3.43): weight uses omega_m >= sup |omega_r|", "(3.43)",
                    f"trigger.omega_m >= {_g(b.omega_m)} rad/s", f"omega_m = {trig.omega_m:g}",
                    ok, "the weight of E_y in (3.43) is smaller than Theorem 4 assumes",
                    {"required": b.omega_m, "actual": trig.omega_m}))
    if ctrl.name == "proposed_et" and gamma is not None and b.omega_m <= 0.0:
        rows.append(Row("theorem4.undefined", "Theorem 4: gain conditions", "(3.45)",
                        "omega_m > 0", "omega_m = 0: (3.45) divides by omega_m, its bounds are "
                        "undefined (Assumption 1 fails)", None))
    elif ctrl.name == "proposed_et" and gamma is not None:
        ends = {}
        for ex_k in (0.0, b.x_m):
            ends[ex_k] = eb = et_gain_bounds(
                surf, v_m=b.v_m, omega_m=b.omega_m, omega_dot_m=b.omega_dot_m, x_m=b.x_m,
                y_m=b.y_m, k_s=ctrl.k_s, delta=trig.delta, gamma1=float(gamma[0]),
                gamma2=float(gamma[1]), ex_k=ex_k, beta1=ex_k + ctrl.beta3, beta2=ctrl.beta2,
                beta3=ctrl.beta3)
        # both sides of the beta_1 condition are affine in |E_x_k|: beta_1 = |E_x_k| + beta_3
        # meets the bound A delta + beta_3 + slope |E_x_k| only where |E_x_k| >= A delta / (1 - slope)
        slope = (ends[b.x_m].beta1_min - ends[0.0].beta1_min) / b.x_m
        e_star = ((ends[0.0].beta1_min - ctrl.beta3) / (1.0 - slope) if slope < 1.0
                  else math.inf)
        why = (f"with beta_1 = |E_x_k| + beta_3 the condition holds only for |E_x_k| >= "
               f"{_g(e_star)} m, whatever beta_3: near E_x = 0 Theorem 4's stability guarantee "
               "does not apply")
        for ex_k, eb in ends.items():
            rows.append(Row(f"theorem4.beta1.{'0' if ex_k == 0 else 'x_m'}",
                            f"Theorem 4: beta_1 at |E_x_k| = {ex_k:.3g}", "(3.45)",
                            f"beta_1 >= {_g(eb.beta1_min)}", f"beta_1 = |E_x_k| + beta_3 = "
                            f"{ex_k + ctrl.beta3:.4g}", bool(eb.satisfied["beta1"]), why,
                            {"required": eb.beta1_min, "actual": ex_k + ctrl.beta3,
                             "E_x_min": e_star}))
        rows.append(Row("theorem4.beta2", "Theorem 4: beta_2", "(3.45)",
                        f"beta_2 >= {_g(eb.beta2_min)}", f"beta_2 = {ctrl.beta2:g}",
                        bool(eb.satisfied["beta2"]), "a sufficient condition: Theorem 4's "
                        "stability guarantee does not apply",
                        {"required": eb.beta2_min, "actual": ctrl.beta2}))
        rows.append(Row("theorem4.beta3", "Theorem 4: beta_3", "(3.45)",
                        f"beta_3 >= {_g(eb.beta3_min)}", f"beta_3 = {ctrl.beta3:g}",
                        bool(eb.satisfied["beta3"]), "a sufficient condition: Theorem 4's "
                        "stability guarantee does not apply",
                        {"required": eb.beta3_min, "actual": ctrl.beta3}))
    z = zeno_bound(sc, b)
    informative = z["bound"] >= sc.simulation.dt
    rows.append(Row("theorem5.zeno", "Theorem 5: inter-event lower bound", "(3.49)",
                    f"delta / Gamma >= dt = {sc.simulation.dt:g} s to say anything here",
                    f"delta / Gamma = {z['bound']:.3g} s (a priori Gamma = {z['Gamma']:.4g})"
                    + ("" if informative else ": below one step, the bound says nothing about "
                       "this discretisation"), True if informative else None, values=z))


def command_bound(sc: Scenario, b: Bounds, points: int = 7) -> tuple[float, float]:
    """``(sup |v|, sup |omega|)`` of the controller's command over ``Omega_E``, evaluated on a
    grid (``points`` values of each of ``E_x, E_y, E_theta``, ``omega_r`` at ``+-omega_m``,
    ``v_r`` at ``+-v_m`` and ``d_hat`` at the corners of ``+-delta_1``): a grid estimate of the
    supremum, not a proof."""
    ctrl, surf = sc.controller, sc.surface
    compute = python_function(ctrl.compute)
    p = np.ascontiguousarray(ctrl.pack(surf), dtype=np.float64)
    vs, ws = 0.0, 0.0
    for ex in np.linspace(-b.x_m, b.x_m, points):
        for ey in np.linspace(-b.y_m, b.y_m, points):
            for eth in np.linspace(-math.pi, math.pi, points):
                E = (float(ex), float(ey), float(eth))
                for wr in {b.omega_m, -b.omega_m}:
                    for vr in {b.v_m, -b.v_m}:
                        ref = np.array([0.0, 0.0, 0.0, vr, wr, 0.0, b.omega_dot_m])
                        x = np.ascontiguousarray(ctrl.initial_state(surf, np.array(E), ref),
                                                 dtype=np.float64)
                        for dh in ((b.d_bar[0], b.d_bar[1]), (-b.d_bar[0], -b.d_bar[1])):
                            V = compute(p, x.copy(), 0.0, sc.simulation.dt, E, ref, dh)[0]
                            if np.isfinite(V[0]) and np.isfinite(V[1]):
                                vs, ws = max(vs, abs(V[0])), max(ws, abs(V[1]))
    return vs, ws


def zeno_bound(sc: Scenario, b: Bounds | None = None) -> dict:
    """(3.49) from a priori quantities: ``{"Gamma", "bound", "v_bar", "omega_bar"}``."""
    b = b or bounds(sc)
    v_bar, w_bar = command_bound(sc, b)
    weight = sc.trigger.weight(sc.surface)
    gam = inter_event_gamma(v_m=b.v_m, omega_m=b.omega_m, x_m=b.x_m, y_m=b.y_m, weight=weight,
                            v_bar=v_bar, omega_bar=w_bar, d_bar=b.d_bar, d_dot_bar=b.d_dot_bar)
    return {"Gamma": gam, "bound": sc.trigger.delta / gam, "v_bar": v_bar, "omega_bar": w_bar}


def _discrete_rows(sc: Scenario, b: Bounds, r_bar, rows: list[Row]) -> None:
    """Conditions of the sampled loop found by this project (not in the article)."""
    from etsmc.observers import AdaptiveObserver

    dt, obs, ctrl = sc.simulation.dt, sc.observer, sc.controller
    if isinstance(obs, AdaptiveObserver) and r_bar is not None:
        slope = obs.sat_k / (2.0 * obs.sat_iota**2)
        lhs = dt * (np.asarray(obs.kappa2) + r_bar) * slope
        rows.append(Row("discrete.observer_euler", "Forward-Euler observer step is stable",
                        "sampled (3.6)", "dt (kappa_2i + r_i) k / (2 iota^2) < 2",
                        f"({lhs[0]:.3g}, {lhs[1]:.3g}) with r_i = r_bar_i = ({_g(r_bar[0])}, "
                        f"{_g(r_bar[1])})", bool(np.all(lhs < 2.0)),
                        "the sampled observer oscillates or diverges; reduce dt or the slope of "
                        "sat (k / (2 iota^2))", {"actual": lhs}))
    if ctrl.name not in ("proposed", "proposed_et"):
        return
    beta = (np.array(ctrl.beta) if ctrl.name == "proposed"
            else np.array([ctrl.beta3 + b.x_m, ctrl.beta2]))
    if ctrl.switching == "sign":
        amp = beta * dt / 2.0
        rows.append(Row("discrete.sign", "Literal sign under a held command", "sampled (3.29)",
                        "a continuous switching function", "sign: the command switches every "
                        f"step, s chatters with amplitude about beta dt / 2 = ({amp[0]:.3g}, "
                        f"{amp[1]:.3g})", False, "expect chattering of the command and of s "
                        "(deviation D2)", {"amplitude": amp}))
        return
    g_end = beta / ctrl.switching_width + ctrl.k + ctrl.k_s**2 * math.exp(ctrl.lambda_s * b.T)
    lhs = g_end * dt
    ok = bool(np.all(lhs < 2.0))
    base = beta / ctrl.switching_width + ctrl.k  # g without the k_s term
    arg = (2.0 / dt - base) / ctrl.k_s**2  # g(t) dt = 2 where exp(lambda_s t) = arg
    cross = [0.0 if a <= 1.0 else (math.log(a) / ctrl.lambda_s if ctrl.lambda_s > 0 else math.inf)
             for a in arg]
    rows.append(Row("discrete.boundary_layer", "Boundary layer stable under sampling",
                    "sampled (3.29)", "g dt < 2 up to t = T, g = beta_i / width + k + k_s^2 "
                    "exp(lambda_s t)", f"g dt = ({lhs[0]:.3g}, {lhs[1]:.3g}) at t = {b.T:g} s",
                    ok, f"the loop chatters inside the layer from about t = {min(cross):.3g} s",
                    {"actual": lhs, "t_cross": cross}))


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


def guard(sc: Scenario, log: Callable[[str], None] | None = None) -> Report:
    """Evaluate :func:`check` before a run: through ``log``, one line per violated condition;
    without ``log``, one :class:`CheckWarning` summarising them (:func:`summary_warning`);
    :class:`CheckError` under ``simulation.on_violation = "error"``."""
    report = check(sc)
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


def diagnose(sc: Scenario, result, report: Report | None = None) -> list[Diagnostic]:
    """Judge a finished run (:func:`judge` on :func:`summarize_run`), and an inter-event time
    below an informative (3.49) bound. Runs that diverged are judged by their status."""
    report = report or check(sc)
    bd = report.bounds
    if len(result.t) < 2:
        return []
    out = judge(sc, bd["omega_m"], bd["d_bar"], bd.get("r_bar"), summarize_run(sc, result))
    t = result.t
    zeno = next((r for r in report.rows if r.key == "theorem5.zeno"), None)
    if zeno is not None and zeno.holds:
        times = t[result.event]
        if len(times) > 1 and float(np.min(np.diff(times))) < zeno.values["bound"] - 1e-12:
            out.append(Diagnostic("theorem5.observed", f"an inter-event time "
                                  f"{float(np.min(np.diff(times))):.3g} s is below the a priori "
                                  f"bound (3.49) {zeno.values['bound']:.3g} s", False))
    return out
