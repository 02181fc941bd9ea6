"""Event triggering: no Zeno, monotone in delta, continuous limit, gain bounds (3.45), channel."""

import json

import numpy as np
import pytest

from etsmc import load_scenario, simulate
from etsmc.components.contract import Context
from etsmc.experiments import exp2
from etsmc.metrics import event_metrics
from etsmc.surface import SurfaceParams
from etsmc.theory import et_gain_bounds


@pytest.fixture(scope="module", params=["exp2_proposed_et", "exp2_nath"])
def et_run(request):
    sc = load_scenario(request.param)
    return sc, simulate(sc)


def test_no_zeno(et_run):
    sc, res = et_run
    assert res.ok
    gaps = np.diff(res.t[res.event])
    assert len(gaps) > 10
    assert gaps.min() > 0 and gaps.min() >= sc.simulation.dt - 1e-12
    assert event_metrics(res)["events"] < len(res.t)  # fewer transmissions than steps


def _zeno_row(dt, gap, finished=True):
    return {"dt": dt, "min_interval": gap, "finished": finished}


def test_zeno_verdict_can_fail():
    # Intervals of one step at every resolution: the smallest interval shrinks with the step.
    rows = [_zeno_row(dt, dt) for dt in (2e-3, 2e-4, 2e-5)]
    assert exp2.zeno_verdict(rows)[0] == "not confirmed"
    # Resolved at the two finest steps, but still one step at the coarse one: a lower bound.
    rows = [_zeno_row(2e-3, 2e-3), _zeno_row(2e-4, 8e-4), _zeno_row(2e-5, 7.8e-4)]
    assert exp2.zeno_verdict(rows)[0] == "holds"
    # ... which violates (3.49) when the a priori bound is above it and the step resolves it.
    assert exp2.zeno_verdict(rows, bound=1e-3)[0] == "does not hold"
    assert exp2.zeno_verdict(rows, bound=1e-4)[0] == "holds"
    # Still moving by more than the tolerance between the two finest steps.
    rows = [_zeno_row(2e-3, 2e-3), _zeno_row(2e-4, 1.2e-3), _zeno_row(2e-5, 6e-4)]
    assert exp2.zeno_verdict(rows)[0] == "not confirmed"
    rows[-1] = _zeno_row(2e-5, 1.2e-3, finished=False)
    assert exp2.zeno_verdict(rows)[0] == "not confirmed"


def test_zeno_study_not_confirmed_when_every_step_triggers():
    sc = load_scenario("exp2_proposed_et").replace(**{"trigger.delta": 1e-300})
    study = exp2.zeno_study(sc, divisions=(1, 10), horizon=0.2)
    assert all(r["min_steps"] == pytest.approx(1.0) for r in study["rows"])
    assert study["verdict"] == "not confirmed"


@pytest.mark.parametrize("switching", exp2.SWITCHINGS)
def test_zeno_study_resolves_a_lower_bound(switching):
    """The a priori (3.49) is below the step; at dt / 100 the smallest interval is resolved
    (many steps long, stable from dt / 10) and above that bound."""
    sc = exp2.scenarios(switching)[0]
    study = exp2.zeno_study(sc, horizon=1.0)
    bound = study["bound"]
    assert study["bound_below_step"] and bound["bound"] < sc.simulation.dt
    assert bound["bound"] <= bound["ceiling"]  # any valid Gamma is at least Gamma_0
    fine = study["rows"][-1]
    assert fine["dt"] < bound["bound"] < fine["min_interval"]
    assert study["verdict"] == "holds"


def test_literal_sign_triggers_far_more_than_the_boundary_layer():
    events = {sw: event_metrics(simulate(exp2.scenarios(sw)[0]))["events"]
              for sw in exp2.SWITCHINGS}
    assert events["sign"] > 4 * events["boundary_layer"]


def test_nath_runs_under_the_same_switching():
    for sw in exp2.SWITCHINGS:
        p, n = exp2.scenarios(sw)
        assert p.controller.switching == n.controller.switching == sw
        assert p.controller.switching_width == n.controller.switching_width


def test_events_fall_as_delta_grows():
    base = load_scenario("exp2_proposed_et")
    counts = [event_metrics(simulate(base.replace(**{"trigger.delta": d})))["events"]
              for d in (0.005, 0.02, 0.08)]
    assert counts[0] > counts[1] > counts[2]
    base = load_scenario("exp2_nath")
    counts = [event_metrics(simulate(base.replace(**{"trigger.rho": r})))["events"]
              for r in (0.005, 0.02, 0.08)]
    assert counts[0] > counts[1] > counts[2]


def test_continuous_trigger_is_the_non_event_triggered_run():
    base = load_scenario("exp2_proposed_et").replace(**{"simulation.duration": 10.0})
    every = simulate(base.replace(trigger={"kind": "every_step"}))
    assert every.event.all()
    # Periodic sampling at one step and the threshold rule at delta -> 0 both send every step
    # and reproduce the continuous run bit for bit.
    for trig in ({"kind": "periodic", "period": base.simulation.dt},
                 {"kind": "article", "delta": 1e-300}):
        res = simulate(base.replace(trigger=trig))
        assert res.event.all()
        assert np.array_equal(res.E, every.E) and np.array_equal(res.V, every.V)


def test_et_controller_is_3_29_on_sampled_values():
    """With beta_1 = |E_x| + beta_3 replaced by beta_3 (E_x = 0 weight), (3.42) is (3.29)."""
    from etsmc.controllers.proposed import ProposedController
    from etsmc.controllers.proposed_et import ProposedETController

    surf = Context(dt=0.01, n_steps=1, surface=SurfaceParams())  # the packing's context
    ref = np.array([0, 0, 0, 0.7, 0.6, 0, 0.0])
    et = ProposedETController(beta2=2.0, beta3=3.0)
    plain = ProposedController(beta1=3.0, beta2=2.0)
    E = (0.0, 0.4, -0.1)  # E_x = 0: the two laws coincide
    assert et.compute(et.pack(surf), np.zeros(0), 1.0, 0.0, E, ref, (0.1, 0.0))[0] == \
        plain.compute(plain.pack(surf), np.zeros(0), 1.0, 0.0, E, ref, (0.1, 0.0))[0]
    # E_x = 1: s_1 = 1 - 0.6 Psi(0.4) = 0.65 is outside the boundary layer (switch = 1), so
    # u_1 grows by |E_x| = 1 and V_1 = u_1 + b u_2 - d_hat_1 by the same amount.
    E = (1.0, 0.4, -0.1)
    v_et = et.compute(et.pack(surf), np.zeros(0), 1.0, 0.0, E, ref, (0.1, 0.0))[0]
    v_pl = plain.compute(plain.pack(surf), np.zeros(0), 1.0, 0.0, E, ref, (0.1, 0.0))[0]
    assert v_et[0] - v_pl[0] == pytest.approx(1.0) and v_et[1] == v_pl[1]


def test_gain_bounds_hand_worked():
    # xi = 0.5, lambda = 1, alpha_3 = 1, omega_m = 0.6: L = 2 * 0.6 / 0.25 = 4.8, m = 2.4.
    # beta_2 >= 2*2 + 0.02 + 0.5 = 4.52; beta_3 >= 2*2 + 1 + (0.1 + 2.4*0.1) * 0.5 = 5.17;
    # braces = 0.7 (1 + 2 sqrt(24.04)) + (0.6 + 2 + 5)(0.25/1.2 + 2.4 (1 + 0.2/0.5)) + 1 + 0.1
    #          + 0.24 = 7.564285 + 27.119333 + 1.34 = 36.023618; beta_1 >= 0.02 * 36.0236 + 6.
    kw = dict(v_m=0.7, omega_m=0.6, omega_dot_m=0.0, x_m=0.1, y_m=0.1, k_s=2.0, delta=0.02,
              gamma1=1.0, gamma2=0.5, ex_k=0.2)
    b = et_gain_bounds(SurfaceParams(), beta1=7.0, beta2=5.0, beta3=6.0, **kw)
    assert b.beta2_min == pytest.approx(4.52)
    assert b.beta3_min == pytest.approx(5.17)
    assert b.beta1_min == pytest.approx(6.720472, abs=1e-6)
    assert b.satisfied == {"beta1": True, "beta2": True, "beta3": True}
    b = et_gain_bounds(SurfaceParams(), beta1=6.5, beta2=4.0, beta3=6.0, **kw)
    assert b.satisfied == {"beta1": False, "beta2": False, "beta3": True}


def test_article_gains_violate_3_45():
    sc = load_scenario("exp2_proposed_et")
    check = exp2.gain_check(sc, simulate(sc))
    assert not any(check["satisfied"].values())  # beta_2 = 2 < 2 k_s + ... = 5.3, etc.
    # ... and beta_2, beta_3 fail whatever the bounds: the floors 2 k_s + delta and 2 k_s.
    c = sc.controller
    assert c.beta2 < check["beta2_floor"] <= check["beta2_min"]
    assert c.beta3 < check["beta3_floor"] <= check["beta3_min"]


def test_small_packet_loss_stays_bounded_and_is_reproducible():
    base = load_scenario("exp2_proposed_et")
    res = simulate(base.replace(**{"channel.loss": 0.05, "channel.seed": 3}))
    again = simulate(base.replace(**{"channel.loss": 0.05, "channel.seed": 3}))
    assert res.ok and np.array_equal(res.E, again.E)
    ev = event_metrics(res)
    assert 0 < ev["lost"] < 0.1 * ev["events"]
    late = res.t >= 30.0
    assert np.max(np.hypot(res.E[late, 0], res.E[late, 1])) < 0.1


def test_delay_breaks_the_loop_beyond_a_few_steps():
    base = load_scenario("exp2_proposed_et")
    err = {}
    for delay in (2, 25):
        res = simulate(base.replace(**{"channel.delay_steps": delay}))
        late = res.t >= 30.0
        err[delay] = np.max(np.hypot(res.E[late, 0], res.E[late, 1]))
    assert err[2] < 0.05 < 1.0 < err[25]


@pytest.mark.slow
def test_reproduce_exp2(tmp_path):
    exp2.reproduce(tmp_path, log=lambda _: None)
    d = tmp_path / "exp2"
    metrics = json.loads((d / "metrics.json").read_text())
    analysis = json.loads((d / "analysis.json").read_text())
    assert set(metrics) == set(analysis) == set(exp2.SWITCHINGS)
    for sw, m in metrics.items():
        assert set(m) == {"proposed_et", "nath_et", "continuous"}
        for k in ("proposed_et", "nath_et"):
            assert set(m[k]) == {"max_abs_error", "max_input", "events", "inter_event"}
            assert set(m[k]["max_abs_error"]) == {"E_x", "E_y", "E_theta"}
            assert set(m[k]["max_input"]) == {"v", "omega"}
            assert set(m[k]["inter_event"]) == {"min", "mean", "max"}
            assert isinstance(m[k]["events"], int)
        assert m["continuous"] == {"events": 30001}
        for n, key in [(14, "position"), (15, "errors"), (16, "sliding"), (17, "inputs"),
                       (18, "intervals"), (19, "events")]:
            assert (d / f"figure{n}_{key}_{sw}.png").stat().st_size > 0
        # The trigger's heading wrap (D4) is inactive: |E_theta - E_theta_k| < 2 max |E_theta|.
        assert max(analysis[sw]["max_abs_E_theta_whole_run"].values()) < np.pi / 2
    for name in ("table.md", "zeno.md", "claims.md", "tradeoff.md", "tradeoff.csv",
                 "tradeoff.png", "channel.md"):
        assert (d / name).stat().st_size > 0
    rows = (d / "tradeoff.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * len(exp2.SWEEP) and len(exp2.SWEEP) >= 10
    assert exp2.SWEEP[-1] / exp2.SWEEP[0] >= 100

    # One verdict column per switching choice, each computed from that choice's numbers.
    lines = [ln for ln in (d / "claims.md").read_text().splitlines() if ln.startswith("| ")]
    head, *body = (ln.strip("| ").split(" | ") for ln in lines)
    assert [h for h in head if h.startswith("Verdict")] == [
        f"Verdict, {exp2.SWITCHING_NAMES[sw]}" for sw in exp2.SWITCHINGS]
    interval = next(r for r in body if "longer maximum inter-event" in r[0])
    zeno = next(r for r in body if r[0].startswith("No Zeno"))
    for i, sw in enumerate(exp2.SWITCHINGS):
        p, n = metrics[sw]["proposed_et"], metrics[sw]["nath_et"]
        longer = n["inter_event"]["max"] > p["inter_event"]["max"]
        assert interval[1 + i] == ("holds" if longer else "does not hold")
        assert zeno[1 + i] == analysis[sw]["zeno_3_49"]["verdict"]
