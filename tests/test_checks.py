"""The theory calculator (etsmc.checks): each condition can hold and can fail, is computed from
a priori bounds of the scenario, and guards runs (warnings, on_violation, degraded status)."""

import json
import math
import warnings

import numpy as np
import pytest
from helpers import cli as etsmc_cli

import etsmc
from etsmc.checks import CheckError, CheckWarning, bounds, check, diagnose, guard
from etsmc.functions import alpha_coefficients

LINE = {"reference.omega": {"constant": 0.0}, "simulation.duration": 40.0}


def rows(sc):
    return {r.key: r for r in check(sc).rows}


def test_exp2_gains_violate_3_45_with_required_and_actual():
    r = rows(etsmc.load_scenario("exp2_proposed_et"))
    for key in ("theorem4.beta2", "theorem4.beta3", "theorem4.beta1.0"):
        assert r[key].holds is False
        assert r[key].values["required"] > r[key].values["actual"]
    assert r["theorem4.beta3"].values["actual"] == 3.0
    # beta_3 >= 2 k_s + gamma_1 + b_bar gamma_2 from the a priori gamma of Theorem 1
    b = bounds(etsmc.load_scenario("exp2_proposed_et"))
    g = r["theorem1.gamma"].values["gamma"]
    assert r["theorem4.beta3"].values["required"] == pytest.approx(2 * 2.0 + g[0] + b.b_bar * g[1])


def test_gains_that_meet_3_45_pass_except_near_zero_error():
    sc = etsmc.load_scenario("exp2_proposed_et").replace(
        **{"controller.beta2": 10.0, "controller.beta3": 20.0, "trigger.delta": 0.005})
    r = rows(sc)
    assert all(r[k].holds for k in ("theorem4.beta1.x_m", "theorem4.beta2", "theorem4.beta3"))
    # (3.45) asks beta_1 >= {...} delta + beta_3 and (3.42) sets beta_1 = |E_x_k| + beta_3: at
    # E_x_k = 0 no gain meets it; the row says from which |E_x_k| on it holds
    for beta3 in (3.0, 30.0, 300.0):
        row = rows(sc.replace(**{"controller.beta3": beta3}))["theorem4.beta1.0"]
        assert row.holds is False
        assert 0.0 < row.values["E_x_min"] < sc.robot.initial_pose[0] ** 2 + 1.0
        assert "whatever beta_3" in row.consequence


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
    r = rows(sc.replace(**{"controller.beta": [gamma[0] + 1.0, gamma[1] + 1.0]}))
    assert r["theorem3.K1"].holds is True
    assert r["theorem3.K1"].values["K1"] == pytest.approx(math.sqrt(2.0))
    assert math.isfinite(r["theorem3.T_rc"].values["T_rc"])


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
    ok = etsmc.simulate(etsmc.load_scenario("exp1_case1"))
    assert ok.status == "ok" and ok.diagnostics["run"] == []



def test_cli_check_and_guarded_run(tmp_path):
    p = etsmc_cli("check", "exp2_proposed_et", "--json")
    assert p.returncode == 0  # violated conditions are a finding, not a failure
    assert etsmc_cli("check", "exp2_proposed_et", "--strict").returncode == 4
    report = json.loads(p.stdout)
    assert "theorem4.beta3" in report["violated"]
    p = etsmc_cli("check", "exp2_proposed_et")
    assert "(3.45)" in p.stdout and "NO" in p.stdout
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
