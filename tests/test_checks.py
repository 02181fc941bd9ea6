"""The theory calculator (etsmc.checks): each condition can hold and can fail, is computed from
a priori bounds of the scenario, shows its verdict under each reading of the article, and guards
runs (warnings, on_violation, degraded status, the post-run findings).

Expected values are derived here from the article's equations (the helpers below write out
(2.6)-(2.11) and the bounds of Case 1), not read back from the package."""

import json
import math
import warnings

import numpy as np
import pytest
from helpers import cli as etsmc_cli

import etsmc
from etsmc.checks import (
    CheckError,
    CheckWarning,
    bounds,
    check,
    diagnose,
    guard,
    observed_gamma,
    region_exit,
)
from etsmc.functions import alpha_coefficients
from etsmc.result import Result

LINE = {"reference.omega": {"constant": 0.0}, "simulation.duration": 40.0}


def rows(sc):
    return {r.key: r for r in check(sc).rows}


def hand_alpha(xi=0.5, a3=1.0):
    """``alpha_1 .. alpha_5`` written out from (2.11)."""
    den = 6 * math.sin(2) - 3 * math.sin(1) ** 2
    a1, a2 = a3 / den, (3 * math.sin(2) - 2 * math.sin(1) ** 2) / den * a3
    s2, sx = math.sin(xi) ** 2, xi * math.sin(2 * xi)
    return a1, a2, a3, (2 * s2 - sx) / (s2 - sx) * xi, (s2 - sx) / xi**2 * a1


def hand_f2(xi=0.5, a3=1.0):
    """``f_2(xi) = alpha_2 (xi + 1) + alpha_1 sin^2 xi`` (2.8)."""
    a1, a2, *_ = hand_alpha(xi, a3)
    return a2 * (xi + 1) + a1 * math.sin(xi) ** 2


# Case 1 and Experiment 2 share the a priori bounds: E(0) = (1, 1, 0), so x_m = y_m = 1;
# b_bar = y_m + 2 lambda omega_m alpha_3 x_m / xi = 1 + 2.4 = 3.4 (A.18); Delta_bar = (d_1 + b_bar
# d_2, d_2) = (0.2 + 1.7, 0.5); r_bar = Delta_bar / mu_3 + epsilon; Q = Delta_bar + kappa_2 + r_bar.
B_BAR = 3.4
DELTA_BAR = np.array([0.2 + B_BAR * 0.5, 0.5])
R_BAR = DELTA_BAR / 0.1 + 0.1
Q = DELTA_BAR + 2.0 + R_BAR
GAMMA_STATEMENT = 2.0 * hand_f2() * np.ones(2)  # kappa_1 f_2(xi), Theorem 1's statement
GAMMA_PROOF = GAMMA_STATEMENT + Q  # (3.20)


def gamma_of(big):
    """``gamma = (Gamma_1 + b_bar Gamma_2, Gamma_2)`` (3.21)."""
    return np.array([big[0] + B_BAR * big[1], big[1]])


def test_exp2_gains_violate_3_45_with_required_and_actual():
    r = rows(etsmc.load_scenario("exp2_proposed_et"))
    for key in ("theorem4.beta2", "theorem4.beta3", "theorem4.beta1.0"):
        assert r[key].holds is False
        assert r[key].values["required"] > r[key].values["actual"]
        assert not any(r[key].readings.values())  # under every reading
    assert r["theorem4.beta3"].values["actual"] == 3.0
    # beta_3 >= 2 k_s + gamma_1 + b_bar gamma_2 (3.45), gamma of (3.21) under each reading
    req = r["theorem4.beta3"].values["required_by_reading"]
    for name, big in (("proof", GAMMA_PROOF), ("statement", GAMMA_STATEMENT)):
        g = gamma_of(big)
        assert req[name] == pytest.approx(2 * 2.0 + g[0] + B_BAR * g[1], rel=1e-12)
    assert r["theorem4.beta3"].values["required"] == pytest.approx(88.97, abs=0.01)
    assert r["theorem4.beta3"].reading == "proof"


def test_beta1_of_3_45_under_both_readings():
    """Reading A puts the gain beta_3 on both sides of beta_1's bound: with (3.42)'s
    beta_1 = |E_x_k| + beta_3 it never holds near E_x_k = 0. Reading B (the proof's Case 1)
    asks beta_1 >= {...} delta + the bound of beta_3: gains that meet it pass every row of
    (3.45) by default."""
    base = etsmc.load_scenario("exp2_proposed_et")
    sc = base.replace(**{"controller.beta2": 20.0, "controller.beta3": 120.0,
                         "trigger.delta": 0.005})
    r = rows(sc)
    for key in ("theorem4.beta1.0", "theorem4.beta1.x_m", "theorem4.beta2", "theorem4.beta3"):
        assert r[key].holds is True and r[key].reading in ("proof, B", "proof")
    row = r["theorem4.beta1.0"]
    assert row.readings == {"proof, B": True, "proof, A": False, "statement, B": True,
                            "statement, A": False}
    req = row.values["required_by_reading"]
    beta3_min = r["theorem4.beta3"].values["required_by_reading"]
    for g in ("proof", "statement"):  # B = A less the gain beta_3 plus its bound
        assert req[f"{g}, B"] == pytest.approx(req[f"{g}, A"] - 120.0 + beta3_min[g], rel=1e-12)
    assert "NO" in row.holds_text() and row.holds_text().startswith("yes (")
    # reading A at E_x_k = 0, whatever beta_3 (the row says from which |E_x_k| on it holds)
    for beta3 in (3.0, 30.0, 300.0):
        row = rows(sc.replace(**{"controller.beta3": beta3}))["theorem4.beta1.0"]
        assert row.readings["proof, A"] is False and row.readings["statement, A"] is False
        assert 0.0 < row.values["E_x_min"] < 2.0
        assert "whatever beta_3" in row.consequence
    # the article's gains with the statement's Gamma and a smaller delta: B holds, A does not
    r = rows(base.replace(**{"controller.beta2": 10.0, "controller.beta3": 20.0,
                             "trigger.delta": 0.005}))
    assert r["theorem4.beta1.0"].readings == {"proof, B": False, "proof, A": False,
                                              "statement, B": True, "statement, A": False}
    assert r["theorem4.beta3"].readings == {"proof": False, "statement": True}
    assert r["theorem4.beta3"].holds is False  # the default is the proof's reading


def test_theorem1_gamma_under_the_statement_and_the_proof():
    """Theorem 1 states Gamma_i = kappa_1i f_2(xi); its proof's (3.20) adds Q_i. Rows that
    depend on it keep the proof's verdict in ``holds`` and show both."""
    sc = etsmc.load_scenario("exp1_case1")
    r = rows(sc)
    g = r["theorem1.gamma"].values
    assert np.allclose(g["by_reading"]["proof"]["Gamma"], GAMMA_PROOF, rtol=1e-12)
    assert np.allclose(g["by_reading"]["statement"]["Gamma"], GAMMA_STATEMENT, rtol=1e-12)
    assert np.allclose(g["gamma"], gamma_of(GAMMA_PROOF), rtol=1e-12)
    beta = r["theorem3.beta"]
    assert beta.readings == {"proof": False, "statement": True} and beta.holds is False
    assert np.allclose(beta.values["required"], GAMMA_PROOF, rtol=1e-12)
    assert beta.holds_text() == "NO (statement: yes)"
    assert "(reading proof; NO (statement: yes))" in beta.warning()
    assert r["theorem3.K1"].readings == {"proof": False, "statement": False}
    # beta between the two Gammas: only the statement's reading holds
    mid = (GAMMA_STATEMENT + GAMMA_PROOF) / 2
    r = rows(sc.replace(**{"controller.beta1": mid[0], "controller.beta2": mid[1]}))
    assert r["theorem3.beta"].readings == {"proof": False, "statement": True}
    high = gamma_of(GAMMA_PROOF) + 1.0
    r = rows(sc.replace(**{"controller.beta1": high[0], "controller.beta2": high[1]}))
    assert r["theorem3.beta"].holds_text() == "yes (every reading)"
    assert r["theorem3.K1"].values["K1"] == pytest.approx(math.sqrt(2.0))
    assert set(r["theorem3.T_rc"].values["T_rc_by_reading"]) == {"proof", "statement"}
    # the event-triggered controller has the row too, with beta = (beta_3, beta_2)
    et = rows(etsmc.load_scenario("exp2_proposed_et"))["theorem3.beta"]
    assert list(et.values["actual"]) == [3.0, 2.0] and et.readings["statement"] is True


def test_theorem2_premise_chi_below_half_epsilon():
    """(3.25)-(3.26): f(chi_i) = delta_2i / (mu_2i mu_3i) and chi_i < epsilon_i / 2. With
    Table 1, delta_2 = (0.1, 0.35): f(chi) = (0.1, 0.35), below f(xi), so chi solves
    f_1(chi) = -A chi^2 + B chi (2.7)."""
    _, a2, _, a4, a5 = hand_alpha()
    A, B = a2 / 0.25 + a5, a2 * 5 + a4 * a5
    y = np.array([0.1, 0.35])
    assert np.all(y < hand_f2())
    chi = (B - np.sqrt(B * B - 4 * A * y)) / (2 * A)
    sc = etsmc.load_scenario("exp1_case1")
    row = rows(sc)["theorem2.chi"]
    assert np.allclose(row.values["chi"], chi, rtol=1e-10)
    assert row.holds is False  # epsilon = 0.1 < 2 chi = (0.104, 0.407): Table 1 fails it
    assert np.allclose(row.values["required"], 2 * chi) and list(row.values["actual"]) == [0.1, 0.1]
    eps = list(2 * chi + 0.01)
    assert rows(sc.replace(**{"observer.epsilon": eps}))["theorem2.chi"].holds is True
    # a faster adaptation shrinks chi: mu_2 = 100 gives f(chi) = (0.01, 0.035)
    assert rows(sc.replace(**{"observer.mu2": [100.0, 100.0]}))["theorem2.chi"].holds is True


def test_euler_observer_row_uses_the_largest_slope_of_sat():
    """sat(x) = tanh(k x / (2 (iota^2 - x^2))) is steepest away from 0: for k = iota = 0.1 its
    largest slope is 4.47 times k / (2 iota^2) (finite differences here); with Case 1's a priori
    r_bar = 19.1, dt (kappa_2 + r_bar) max sat' = 0.01 (2 + 19.1) 5 (4.47) = 4.71 > 2."""
    k, iota = 0.1, 0.1
    x = np.linspace(-iota, iota, 400_001)[1:-1]
    slope = np.gradient(np.tanh(k * x / (2 * (iota**2 - x**2))), x)
    factor = slope.max() / (k / (2 * iota**2))
    assert factor == pytest.approx(4.468, abs=1e-3)
    sc = etsmc.load_scenario("exp1_case1")
    row = rows(sc)["discrete.observer_euler"]
    want = 0.01 * (2.0 + R_BAR) * 5.0 * factor
    assert np.allclose(row.values["actual"], want, rtol=1e-5)
    assert row.holds is False
    assert row.values["sat_slope_max"] == pytest.approx(5.0 * factor, rel=1e-5)
    # the e-loop: dt kappa_1 max Psi' with max Psi' = Pi(0) = 1.99 (xi = 0.5)
    _, a2, _, a4, a5 = hand_alpha()
    assert np.allclose(row.values["actual_e"], 0.01 * 2.0 * (a2 * 5 + a4 * a5), rtol=1e-12)
    # a flatter sat (k = 0.02) or a smaller r_bar (mu_3 = 0.5) passes
    assert rows(sc.replace(**{"observer.mu3": [0.5, 0.5]}))["discrete.observer_euler"].holds
    assert rows(sc.replace(**{"simulation.dt": 0.002}))["discrete.observer_euler"].holds
def test_straight_line_violates_assumption_1():
    sc = etsmc.load_scenario("exp1_case1").replace(**LINE)
    r = rows(sc)
    assert r["assumption1.g"].holds is False
    assert "E_y is not controlled while omega_r = 0" in r["assumption1.g"].warning()
    assert math.isinf(r["theorem3.T_rs"].values["T_rs"])
    assert rows(etsmc.load_scenario("exp1_case1"))["assumption1.g"].holds is True


def test_assumption_1_catches_a_zero_crossing_between_samples():
    # omega_r = 0.3 + 0.3 sin(t) touches zero at t = 3 pi / 2 only; a coarse grid misses the
    # exact zero, the derivative widening must not.
    sc = etsmc.load_scenario("exp1_case1").replace(**{
        "reference.omega": {"constant": 0.3, "sinusoids": [{"amplitude": 0.3, "frequency": 1.0,
                                                            "phase": 0.0}]},
        "simulation.dt": 0.1, "simulation.duration": 10.0})
    b = bounds(sc)
    assert b.g == 0.0
    assert b.omega_m >= 0.6 and b.omega_dot_m >= 0.3


def test_theorem_1_condition_and_settling_time_3_8():
    base = etsmc.load_scenario("exp1_case1")
    r = rows(base)
    assert r["theorem1.kappa1"].holds is False
    assert math.isinf(r["theorem1.T_obs"].values["T_obs"])
    need = r["theorem1.kappa1"].values["required"]
    sc = base.replace(**{"observer.kappa1": [need[0] * 1.5, need[1] * 1.5]})
    r = rows(sc)
    assert r["theorem1.kappa1"].holds is True
    # s_hat(0) = s(0): sigma_0 = e(0) = 0, so (3.8) reduces to max_i 1 / (kappa_1i alpha_1 - Q_i)
    a1 = alpha_coefficients(sc.surface.xi, sc.surface.alpha3)[0]
    q = np.array(r["theorem1.kappa1"].values["Q"])
    expect = float(np.max(1.0 / (np.array(sc.observer.kappa1) * a1 - q)))
    assert r["theorem1.T_obs"].values["T_obs"] == pytest.approx(expect)


def test_theorem_3_K1_can_hold():
    sc = etsmc.load_scenario("exp1_case1")
    r = rows(sc)
    assert r["theorem3.K1"].holds is False  # beta_1 = 3 < gamma_1
    gamma = r["theorem3.K1"].values["gamma"]
    assert np.allclose(gamma, gamma_of(GAMMA_PROOF), rtol=1e-12)
    r = rows(sc.replace(**{"controller.beta1": gamma[0] + 1.0,
                          "controller.beta2": gamma[1] + 1.0}))
    assert r["theorem3.K1"].holds is True
    assert r["theorem3.K1"].values["K1"] == pytest.approx(math.sqrt(2.0))
    assert math.isfinite(r["theorem3.T_rc"].values["T_rc"])


def _sampled_command_sup(sc, n=20_000, seed=0):
    """Largest |v|, |omega| of the controller's own kernel at random points of Assumption 2's
    region, the reference's range, the run's times and the corners of the estimate's bound."""
    from etsmc._kernel import python_function
    from etsmc.components.contract import Context

    b = bounds(sc)
    ctrl = sc.controller
    compute = python_function(ctrl.compute)
    p = ctrl.pack(Context.of(sc))
    rng = np.random.default_rng(seed)
    vs = ws = 0.0
    for _ in range(n):
        u = rng.uniform(-1, 1, 3)
        E = (u[0] * b.x_m, u[1] * b.y_m, u[2] * math.pi)
        ref = np.array([0, 0, 0, rng.choice([-1, 1]) * b.v_m, rng.choice([-1, 1]) * b.omega_m,
                        0, 0.0])
        dh = (rng.choice([-1, 1]) * b.d_bar[0], rng.choice([-1, 1]) * b.d_bar[1])
        V = compute(p, np.zeros(0), rng.uniform(0, b.T), sc.simulation.dt, E, ref, dh)[0]
        vs, ws = max(vs, abs(V[0])), max(ws, abs(V[1]))
    return vs, ws


def test_zeno_gamma_bounds_the_command_over_the_run():
    """(3.51)'s Gamma from the command's supremum over the region, the reference's range and
    every time of the run. omega = u_2 - d_hat_2 with u_2 = omega_r + beta_2 sw + k E_theta +
    k_s^2 E_theta / (k_s ||s|| + exp(-lambda_s t)): at E_theta = pi, t = T its bound is reached."""
    from etsmc.theory import inter_event_gamma

    sc = etsmc.load_scenario("exp2_proposed_et")
    z = rows(sc)["theorem5.zeno"]
    w_hand = 0.6 + 2.0 + math.pi + 4 * math.pi / (2 * math.pi + math.exp(-0.05 * 60)) + 0.5
    assert z.values["omega_bar"] == pytest.approx(w_hand, rel=1e-12)
    vs, ws = _sampled_command_sup(sc)
    assert vs <= z.values["v_bar"] and ws <= z.values["omega_bar"]
    b = bounds(sc)
    sampled = inter_event_gamma(v_m=b.v_m, omega_m=b.omega_m, x_m=b.x_m, y_m=b.y_m,
                                weight=4.8, v_bar=vs, omega_bar=ws, d_bar=b.d_bar,
                                d_dot_bar=b.d_dot_bar)
    assert sampled > 80.0  # more than the 78.84 of the command at t = 0 on a grid
    assert z.values["Gamma"] >= sampled and z.values["Gamma"] >= z.values["Gamma_t0"]
    assert z.values["method"] == "bound"
    assert z.values["bound"] == pytest.approx(0.02 / z.values["Gamma"])


def test_zeno_bound_is_a_priori_and_said_uninformative_below_one_step():
    sc = etsmc.load_scenario("exp2_proposed_et")
    z = rows(sc)["theorem5.zeno"]
    assert z.holds is None and z.values["bound"] < sc.simulation.dt
    assert "says nothing" in z.actual
    # a priori: the same for any disturbance realisation seen by a run (no run is made)
    big = rows(sc.replace(**{"trigger.delta": 2.0}))["theorem5.zeno"]
    assert big.values["Gamma"] == pytest.approx(z.values["Gamma"], rel=0.5)
    assert big.values["bound"] > z.values["bound"]


def test_informative_zeno_bound_is_checked_against_the_run():
    sc = etsmc.load_scenario("exp2_proposed_et").replace(
        **{"trigger.delta": 5.0, "simulation.duration": 5.0})
    report = check(sc)
    z = next(r for r in report.rows if r.key == "theorem5.zeno")
    assert z.holds is True
    res = etsmc.simulate(sc, checks=False)
    times = res.t[res.event]
    found = [d.key for d in diagnose(sc, res, report)]
    assert ("theorem5.observed" in found) == bool(np.min(np.diff(times)) < z.values["bound"])


def test_discrete_conditions_fail_when_they_should():
    base = etsmc.load_scenario("exp1_case1")
    r = rows(base.replace(**{"controller.switching_width": 0.01}))
    assert r["discrete.boundary_layer"].holds is False
    assert r["discrete.boundary_layer"].values["t_cross"][0] == 0.0  # g dt >= 2 from the start
    r = rows(base)
    assert r["discrete.boundary_layer"].holds is True
    # 60 s holds; past about 71 s the k_s term makes g dt cross 2 (docs/reproduction.md)
    r = rows(base.replace(**{"simulation.duration": 120.0}))
    assert r["discrete.boundary_layer"].holds is False
    assert 65.0 < r["discrete.boundary_layer"].values["t_cross"][0] < 75.0
    r = rows(base.replace(**{"controller.switching": "sign"}))
    assert r["discrete.sign"].holds is False
    r = rows(base.replace(**{"simulation.dt": 0.1, "simulation.duration": 10.0}))
    assert r["discrete.observer_euler"].holds is False


def test_boundary_layer_row_holds_the_command_for_the_period():
    """Periodic sampling holds the command for the period h: g h with g = beta / width + k +
    k_s^2 exp(lambda_s T) = 3 / 0.05 + 1 + 4 exp(3) = 141.3; every step (h = 0.01 s) g h = 1.41,
    a period of 0.05 s gives 7.07 (unstable inside the layer)."""
    base = etsmc.load_scenario("exp1_case1")
    g = 3 / 0.05 + 1 + 4 * math.exp(0.05 * 60)
    r = rows(base)["discrete.boundary_layer"]
    assert r.holds is True and np.allclose(r.values["actual"], g * 0.01)
    per = rows(base.replace(trigger={"kind": "periodic", "period": 0.05}))
    r = per["discrete.boundary_layer"]
    assert r.holds is False and r.values["hold"] == pytest.approx(0.05)
    assert np.allclose(r.values["actual"], g * 0.05)
    assert "the period, 5 steps" in r.actual
    # the literal sign chatters with beta h / 2
    sign = rows(base.replace(trigger={"kind": "periodic", "period": 0.05},
                             **{"controller.switching": "sign"}))["discrete.sign"]
    assert np.allclose(sign.values["amplitude"], 3 * 0.05 / 2)
    # a period shorter than a step is one step
    assert rows(base.replace(trigger={"kind": "periodic", "period": 0.004}))[
        "discrete.boundary_layer"].values["hold"] == pytest.approx(0.01)


def test_guard_warns_and_errors():
    sc = etsmc.load_scenario("exp1_case1").replace(**LINE)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        guard(sc)
    assert any("assumption1.g" in str(w.message) for w in caught
               if issubclass(w.category, CheckWarning))
    with pytest.raises(CheckError, match="Assumption 1"):
        guard(sc.replace(**{"simulation.on_violation": "error"}))
    with pytest.raises(CheckError):
        etsmc.simulate(sc.replace(**{"simulation.on_violation": "error"}))


def test_straight_line_run_is_degraded_not_ok():
    sc = etsmc.load_scenario("exp1_case1").replace(**LINE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CheckWarning)
        res = etsmc.simulate(sc)
    assert res.status == "degraded" and res.finished and not res.ok
    assert "E_y" in res.message
    assert res.diagnostics["violated"][0]["key"] == "assumption1.g"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CheckWarning)
        ok = etsmc.simulate(etsmc.load_scenario("exp1_case1"))
    assert ok.status == "ok" and ok.diagnostics["run"] == []


def test_a_run_that_leaves_assumption_2s_region_is_reported():
    """Case 2 starts at E(0) = (2.47, 0.35, pi/4): y_m = max(|E_y(0)|, xi) = 0.5, and the run's
    |E_y| reaches 1.695 m: a warning-level finding (the a priori bounds do not cover the run),
    not a degraded run."""
    sc = etsmc.load_scenario("exp1_case2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CheckWarning)
        res = etsmc.simulate(sc)
    assert res.status == "ok"
    found = {d["key"]: d for d in res.diagnostics["run"]}
    d = found["assumption2.region"]
    assert d["degrades"] is False
    ey = np.abs(res.E[:, 1])
    k = int(np.argmax(ey))
    assert ey[k] == pytest.approx(1.695, abs=1e-3)
    assert f"max |E_y| = {ey[k]:.4g} m at t = {res.t[k]:.3g} s" in d["message"]
    assert f"{ey[k] - 0.5:.3g} m beyond y_m = 0.5 m" in d["message"]
    exit_ = region_exit(res, bounds(sc).x_m, 0.5)
    assert set(exit_) == {"E_y"}  # E_x starts at its largest value, x_m = |E_x(0)|
    assert exit_["E_y"]["from"] == res.t[np.argmax(ey > 0.5 * (1 + 1e-9))]


def _synthetic(n=101, dt=0.01, E=None, d_hat=None):
    t = np.arange(n) * dt
    z2, z3 = np.zeros((n, 2)), np.zeros((n, 3))
    return Result(t=t, q=z3, q_ref=z3, E=E if E is not None else z3, V=z2, s=z2, d=z2,
                  d_hat=d_hat if d_hat is not None else z2, r=z2, event=np.ones(n, bool),
                  lost=np.zeros(n, bool), dt=dt)


def test_observed_gamma_of_a_designed_run():
    """Ramps E = (0.1, -0.2, 0.05) t, d_hat = (0.3, -0.1) t: (3.51)'s sum is 0.1 + 4.8 (0.2) +
    0.05 + 0.3 + 0.1 = 1.51 at every step; a heading that wraps across pi counts its short
    way round."""
    sc = etsmc.load_scenario("exp2_proposed_et")
    t = np.arange(101) * 0.01
    E = np.stack([0.1 * t, -0.2 * t, 0.05 * t], axis=1)
    seen = observed_gamma(sc, _synthetic(E=E, d_hat=np.stack([0.3 * t, -0.1 * t], axis=1)))
    assert seen["sup"] == pytest.approx(1.51, rel=1e-9) and seen["first"] == pytest.approx(1.51)
    E2 = E.copy()
    E2[:, 2] = np.angle(np.exp(1j * (math.pi - 0.2 + 0.5 * t)))  # wraps to -pi at t = 0.4
    seen = observed_gamma(sc, _synthetic(E=E2))
    assert seen["sup"] == pytest.approx(0.1 + 4.8 * 0.2 + 0.5, rel=1e-6)
    # a run faster than the a priori Gamma is reported (not degraded); the designed one is not
    fast = _synthetic(E=np.stack([100.0 * t, 0 * t, 0 * t], axis=1))
    keys = {d.key: d for d in diagnose(sc, fast)}
    assert "theorem5.gamma" in keys and keys["theorem5.gamma"].degrades is False
    assert "assumption2.region" in keys  # |E_x| = 100 t leaves x_m = 1 too
    slow = _synthetic(E=E * 0.1)
    assert [d.key for d in diagnose(sc, slow)] == []



def test_cli_check_and_guarded_run(tmp_path):
    p = etsmc_cli("check", "exp2_proposed_et", "--json")
    assert p.returncode == 0  # violated conditions are a finding, not a failure
    assert etsmc_cli("check", "exp2_proposed_et", "--strict").returncode == 4
    report = json.loads(p.stdout)
    assert "theorem4.beta3" in report["violated"]
    by_key = {r["key"]: r for r in report["rows"]}
    assert by_key["theorem4.beta1.0"]["values"]["readings"] == {
        "proof, B": False, "proof, A": False, "statement, B": False, "statement, A": False}
    assert by_key["theorem4.beta1.0"]["values"]["reading"] == "proof, B"
    assert by_key["theorem3.beta"]["values"]["readings"] == {"proof": False, "statement": True}
    assert set(by_key["theorem4.beta3"]["values"]["required_by_reading"]) == {"proof",
                                                                              "statement"}
    assert "theorem2.chi" in report["violated"]
    p = etsmc_cli("check", "exp2_proposed_et")
    assert "(3.45)" in p.stdout and "NO (statement: yes)" in p.stdout
    line = tmp_path / "line.toml"
    line.write_text('name = "line"\n[simulation]\nduration = 40.0\n[robot]\n'
                    'initial_pose = [0.0, -1.0, 0.0]\n[reference]\nomega = { constant = 0.0 }\n')
    p = etsmc_cli("check", str(line))
    assert p.returncode == 0 and "Assumption 1" in p.stdout
    p = etsmc_cli("run", str(line), "--out", str(tmp_path / "o"), "--no-figures", "--verbose")
    assert p.returncode == 0, p.stderr
    assert "E_y is not controlled while omega_r = 0" in p.stderr
    assert "degraded" in p.stdout and "run degraded" in p.stderr
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["status"] == "degraded"
    assert metrics["diagnostics"]["violated"][0]["key"] == "assumption1.g"
    strict = tmp_path / "strict.toml"
    strict.write_text(line.read_text().replace("duration = 40.0",
                                               'duration = 40.0\non_violation = "error"'))
    p = etsmc_cli("run", str(strict), "--out", str(tmp_path / "s"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Assumption 1" in p.stderr
    assert not (tmp_path / "s" / "result.npz").exists()


def test_reference_against_the_wheel_speed_limit():
    base = etsmc.load_scenario("exp1_case1")
    fits = rows(base.replace(actuator={"kind": "limited", "wheel_speed_max": 30.0}))
    assert fits["actuator.wheel_speed"].holds is True
    # v_r = 0.7 m/s, omega_r = 0.6 rad/s: (0.7 + 0.6 * 0.15) / 0.05 = 15.8 rad/s
    assert fits["actuator.wheel_speed"].values["actual"] == pytest.approx(15.8)
    tight = rows(base.replace(actuator={"kind": "limited", "wheel_speed_max": 10.0}))
    assert tight["actuator.wheel_speed"].holds is False
    assert "actuator.wheel_speed" not in rows(base)  # no limit, no row


def test_the_certified_study_constrains_every_row_that_can_fail():
    """tune_exp1_certified's check patterns select every row of `etsmc check` that has a
    verdict, over its tuned ranges (so that a feasible trial, hence every exported point, passes
    `etsmc check` with exit 0), and a design meeting every row exists: kappa_1 above Theorem 1's
    bound, beta above (3.20)-(3.21)'s gamma, the boundary layer wide enough for g dt < 2."""
    import fnmatch

    pytest.importorskip("optuna")
    from etsmc.tuning.scenario import base_data, load_tune_scenario, trial_scenario

    ts = load_tune_scenario("tune_exp1_certified")
    data = base_data(ts.scenario)
    rng = np.random.default_rng(1)
    for _ in range(5):
        values = {p.key: float(math.exp(rng.uniform(math.log(p.low), math.log(p.high))))
                  for p in ts.spec.param}
        rep = check(trial_scenario(data, ts.spec, values))
        for row in rep.rows:
            if row.holds is not None:
                assert any(fnmatch.fnmatchcase(row.key, pat) for pat in ts.spec.checks), row.key
    sc = etsmc.load_scenario("tune_exp1_certified")
    assert {r.key for r in check(sc).violated} >= {"theorem1.kappa1", "theorem3.K1"}  # Table 1
    sc = sc.replace(**{"observer.mu3": [0.9, 0.9], "observer.kappa2": [0.5, 0.5],
                       "observer.epsilon": [0.05, 0.05], "surface.lam": 0.5,
                       "controller.k_s": 0.5})
    need = rows(sc)["theorem1.kappa1"].values["required"]
    sc = sc.replace(**{"observer.kappa1": list(1.05 * need)})
    gamma = rows(sc)["theorem3.K1"].values["gamma"]
    beta = 1.05 * gamma
    width = 1.05 * beta[0] / (2 / 0.01 - 1.0 - 0.25 * math.exp(3.0))
    sc = sc.replace(**{"controller.beta1": beta[0], "controller.beta2": beta[1],
                    "controller.switching_width": width})
    rep = check(sc)
    assert rep.violated == []
    assert all(all(r.readings.values()) for r in rep.rows if r.readings)  # statement's too


def test_the_run_guard_checks_each_scenario_object_once():
    """Running one scenario again costs no check (issue: the guard cost as much as the run); a
    changed scenario is a new object and is checked anew; the cache does not keep a scenario
    alive."""
    import gc
    import weakref

    from etsmc.checks import _GUARDED, guarded_report

    sc = etsmc.load_scenario("exp1_case1")
    first = guarded_report(sc)
    assert guarded_report(sc) is first
    assert [r.key for r in first.violated] == [r.key for r in check(sc).violated]
    other = sc.replace(**{"observer.kappa1": [100.0, 100.0]})
    assert guarded_report(other) is not first
    assert "theorem1.kappa1" not in [r.key for r in guarded_report(other).violated]
    gone = weakref.ref(other)
    n = len(_GUARDED)
    del other
    gc.collect()
    assert gone() is None and len(_GUARDED) == n - 1
