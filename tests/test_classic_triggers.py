"""The classic event-triggering rules as components: Tabuada's relative threshold with an
absolute floor (kind ``relative``) and Girard's dynamic rule (kind ``dynamic``).

Designed inputs tell them apart from the article's rule (3.43)-(3.44) and from each other, with
expected values worked by hand from the rules as the modules state them; a closed-loop run of
Experiment 2's scenario through :func:`etsmc.simulate`, the Monte Carlo batch and ``etsmc
check``/``run`` shows them working on every path.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from helpers import cli
from hypothesis import given
from hypothesis import strategies as st

import etsmc
from etsmc.components import check_component, kinds
from etsmc.components.contract import Context
from etsmc.metrics import METRICS, run_metrics
from etsmc.montecarlo import COL_METRICS, COL_STATUS, _listify, check_variations, run_batch, sample

TRIGGERS = kinds("trigger")
Relative, Dynamic, Article = TRIGGERS["relative"], TRIGGERS["dynamic"], TRIGGERS["article"]
REF = np.zeros(7)  # the rules read no reference
D = (0.05, -0.02)  # d_hat equal to the d_hat last sent: only the error differs
DT = 0.002  # Experiment 2's step, s
TX = [m.key for m in METRICS].index("transmissions")


def packed(record, dt: float = DT):
    """``(p, w)`` of ``record`` on Experiment 2's scenario with step ``dt``."""
    sc = etsmc.load_scenario("exp2_proposed_et")
    ctx = Context.of(sc, dt=dt)
    return record.pack(ctx), record.initial_state(ctx)


def sends(record, E, E_sent, w=None, dt: float = DT) -> bool:
    p, w0 = packed(record, dt)
    w = w0 if w is None else np.asarray(w, dtype=np.float64)
    return bool(type(record).check(p, w, 0.5, E, D, E_sent, D, REF)[0])


@pytest.mark.parametrize("kind", ["relative", "dynamic"])
def test_conformance(kind):
    check_component(TRIGGERS[kind])
    assert TRIGGERS[kind]().kind == kind


def test_relative_threshold_by_hand():
    """|E| = 0.5 m, so the threshold is 0.3 (0.5) + 0.001 = 0.151 m (defaults)."""
    rel = Relative()
    assert (rel.sigma, rel.eps, rel.c_theta) == (0.3, 0.001, 1.0)
    E = (0.3, 0.4, 0.0)
    assert not sends(rel, E, (0.3 + 0.1509, 0.4, 0.0))
    assert sends(rel, E, (0.3 + 0.1511, 0.4, 0.0))
    assert sends(rel, E, (0.3, 0.4, 0.1511))  # the heading counts with c_theta = 1 m/rad
    # c_theta = 2 m/rad: E = (0, 0, 0.25 rad) has |E| = 0.5 m; e_theta = 0.0755 rad is 0.151 m
    heavy = Relative(c_theta=2.0)
    assert not sends(heavy, (0.0, 0.0, 0.25), (0.0, 0.0, 0.25 + 0.0754))
    assert sends(heavy, (0.0, 0.0, 0.25), (0.0, 0.0, 0.25 + 0.0756))


def test_relative_wraps_the_heading_difference():
    """Headings of pi - 0.01 and -pi + 0.01 are 0.02 rad apart, not 2 pi - 0.02."""
    E = (0.0, 0.0, -math.pi + 0.01)
    assert not sends(Relative(), E, (0.0, 0.0, math.pi - 0.01))
    assert sends(Relative(), E, (0.0, 0.0, -math.pi + 0.01 + 0.95))


def test_relative_is_not_the_articles_absolute_rule():
    """Near the reference the relative rule sends for an error the article's delta = 0.02
    ignores; far from it the article sends where the relative threshold has room."""
    rel, art = Relative(), Article()
    near, near_sent = (0.001, 0.0, 0.0), (0.004, 0.0, 0.0)  # |e| = 0.003 > 0.3 (0.001) + 0.001
    assert sends(rel, near, near_sent) and not sends(art, near, near_sent)
    far, far_sent = (1.0, 1.0, 0.0), (1.05, 1.0, 0.0)  # |e| = 0.05 > delta, < 0.3 sqrt(2)
    assert sends(art, far, far_sent) and not sends(rel, far, far_sent)


def test_the_floor_stops_sending_as_the_error_vanishes():
    """Without the floor any change sends near E = 0; with it, changes up to eps do not."""
    E, E_sent = (1e-6, 0.0, 0.0), (2e-6, 0.0, 0.0)
    assert sends(Relative(eps=0.0), E, E_sent)
    assert not sends(Relative(eps=0.001), E, E_sent)
    assert not sends(Dynamic(eps=0.001), E, E_sent)
    assert sends(Dynamic(eps=0.0), E, E_sent)


def test_dynamic_step_by_hand():
    """E = (0.3, 0.4, 0): |E|^2 = 0.25 m^2, sigma |E|^2 = 0.0625; e = (0.3, 0, 0): |e|^2 =
    0.09, margin g = -0.0275 m^2: the static rule sends (|e| = 0.3 > sqrt(0.25) 0.5)."""
    dyn = Dynamic()
    assert (dyn.sigma, dyn.eps, dyn.lam, dyn.theta, dyn.eta0) == (0.25, 0.0, 0.1, 0.3, 0.0)
    p, _ = packed(dyn)
    E, E_sent = (0.3, 0.4, 0.0), (0.6, 0.4, 0.0)
    assert sends(Relative(sigma=0.5, eps=0.0), E, E_sent)
    # eta = 0.01: 0.01 + 0.3 (-0.0275) = 0.00175 >= 0, silent; eta decays by Euler's step
    w = np.array([0.01])
    event, w = Dynamic.check(p, w, 0.5, E, D, E_sent, D, REF)
    assert not event
    assert w[0] == pytest.approx(0.01 + DT * (-0.1 * 0.01 - 0.0275), rel=1e-12)
    # eta = 0: an event; the step integrates the margin with e = 0 (the sample was sent)
    w = np.array([0.0])
    event, w = Dynamic.check(p, w, 0.5, E, D, E_sent, D, REF)
    assert event
    assert w[0] == pytest.approx(DT * 0.0625, rel=1e-12)
    # at the values last sent: no event, eta grows by dt sigma |E|^2
    w = np.array([0.002])
    event, w = Dynamic.check(p, w, 0.5, E, D, E, D, REF)
    assert not event
    assert w[0] == pytest.approx(0.002 + DT * (-0.1 * 0.002 + 0.0625), rel=1e-12)


finite = st.floats(-1.0, 1.0, allow_nan=False)
poses = st.tuples(finite, finite, st.floats(-math.pi, math.pi))


@given(E=poses, E_sent=poses, sigma=st.floats(0.01, 0.99), eps=st.sampled_from([0.0, 0.01]))
def test_dynamic_with_no_budget_is_the_static_rule(E, E_sent, sigma, eps):
    """With eta = 0 the dynamic rule sends exactly when |e|^2 > sigma |E|^2 + eps^2; with eps = 0
    that is the relative kind with sigma' = sqrt(sigma)."""
    nE = E[0] ** 2 + E[1] ** 2 + E[2] ** 2
    de = math.remainder(E_sent[2] - E[2], 2 * math.pi)
    ne = (E_sent[0] - E[0]) ** 2 + (E_sent[1] - E[1]) ** 2 + de**2
    margin = sigma * nE + eps**2 - ne
    if abs(margin) < 1e-9:  # on the boundary rounding decides
        return
    assert sends(Dynamic(sigma=sigma, eps=eps), E, E_sent, w=[0.0]) == (margin < 0)
    if eps == 0.0 and abs(math.sqrt(ne) - math.sqrt(sigma * nE)) > 1e-9:
        assert sends(Relative(sigma=math.sqrt(sigma), eps=0.0), E, E_sent) == (margin < 0)


def first_event(record, steps: int, reset_eta: bool = False) -> int:
    """The first step at which ``record`` sends while the error drifts away from the value last
    sent, E_k = E_sent + k (0.002, -0.001, 0.001) (engine order: the check, then the step)."""
    p, w = packed(record)
    E_sent = (0.3, 0.4, 0.1)
    for k in range(1, steps):
        if reset_eta:
            w[:] = 0.0
        E = (E_sent[0] + 0.002 * k, E_sent[1] - 0.001 * k, E_sent[2] + 0.001 * k)
        event, w = type(record).check(p, w, k * DT, E, D, E_sent, D, REF)
        if event:
            return k
    return steps


def test_dynamic_stays_silent_longer_than_the_static_rule_thanks_to_eta():
    """With the same sigma (the static rule is ``relative`` with sqrt(sigma), eps = 0), the
    dynamic rule sends later, because eta stored the static rule's margin while it had one; with
    eta forced to zero at each step it sends at the static rule's step."""
    static = first_event(Relative(sigma=0.5, eps=0.0), 400)
    dynamic = first_event(Dynamic(), 400)
    assert 1 < static < dynamic < 400
    assert first_event(Dynamic(), 400, reset_eta=True) == static
    assert first_event(Dynamic(eta0=0.05), 400) > dynamic  # a larger starting budget


@given(E=st.lists(poses, min_size=2, max_size=40), lam=st.floats(0.01, 10.0),
       theta=st.floats(0.01, 10.0), dt=st.floats(1e-4, 0.05), sigma=st.floats(0.01, 0.99),
       eta0=st.floats(0.0, 1.0))
def test_eta_never_negative_and_forward_euler_exactly(E, lam, theta, dt, sigma, eta0):
    """Driven as the engine drives it (E_sent updated at each event), eta stays >= 0 and each
    step is forward Euler of -lam eta + g, g after the decision, where dt (lam + 1/theta) <= 1
    (the projection onto eta >= 0 never acts)."""
    if dt * (lam + 1.0 / theta) > 1.0:
        theta = 2.0 * dt / (1.0 - dt * lam)
    rec = Dynamic(sigma=sigma, lam=lam, theta=theta, eta0=eta0)
    p, w = packed(rec, dt)
    E_sent = E[0]
    for Ek in E[1:]:
        eta = w[0]
        nE = Ek[0] ** 2 + Ek[1] ** 2 + Ek[2] ** 2
        de = math.remainder(E_sent[2] - Ek[2], 2 * math.pi)
        ne = (E_sent[0] - Ek[0]) ** 2 + (E_sent[1] - Ek[1]) ** 2 + de**2
        event, w = Dynamic.check(p, w, 0.0, Ek, D, E_sent, D, REF)
        g = sigma * nE - (0.0 if event else ne)
        assert w[0] >= 0.0
        assert w[0] == pytest.approx(eta + dt * (-lam * eta + g), rel=1e-9, abs=1e-15)
        if event:
            E_sent = Ek


def test_a_coarse_step_is_projected_onto_eta_nonnegative():
    """dt (lam + 1/theta) = 0.5 (0.1 + 100) > 1: Euler's step from eta = 0.01 with the margin
    -0.0275 m^2 the rule tolerates (0.01 + 0.01 (-0.0275) >= 0) would give 0.01 - 0.5 (0.001 +
    0.0275) < 0; the projection keeps eta at 0."""
    rec = Dynamic(theta=0.01)
    p, _ = packed(rec, dt=0.5)
    w = np.array([0.01])
    event, w = Dynamic.check(p, w, 0.5, (0.3, 0.4, 0.0), D, (0.6, 0.4, 0.0), D, REF)
    assert not event and 0.01 + 0.5 * (-0.1 * 0.01 - 0.0275) < 0.0
    assert w[0] == 0.0


def short(kind: str, **params) -> etsmc.Scenario:
    """Experiment 2's scenario, 10 s (steady state from 8 s), with the trigger ``kind``."""
    sc = etsmc.load_scenario("exp2_proposed_et")
    return sc.replace(**{"simulation.duration": 10.0, "metrics.steady_start": 8.0,
                         "trigger": {"kind": kind, **params}})


def run(sc: etsmc.Scenario):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return etsmc.simulate(sc)


def test_dynamic_replayed_on_a_closed_loop_run():
    """The dynamic rule replayed on the errors a closed-loop run logged (as the controller saw
    them) gives the run's events, keeps eta >= 0, and holds back samples the static rule with
    the same sigma would have sent."""
    sc = short("dynamic")
    res = run(sc)
    assert res.ok
    p, w = packed(sc.trigger)
    p_static, _ = packed(Relative(sigma=0.5, eps=0.0))
    E_sent, d_sent = tuple(res.E_meas[0]), tuple(res.d_hat[0])
    held_back = 0
    etas = []
    for k in range(1, len(res.t)):
        E, d = tuple(res.E_meas[k]), tuple(res.d_hat[k])
        static = Relative.check(p_static, np.zeros(0), res.t[k], E, d, E_sent, d_sent, REF)[0]
        event, w = Dynamic.check(p, w, res.t[k], E, d, E_sent, d_sent, REF)
        assert event == bool(res.event[k]), k
        etas.append(w[0])
        held_back += static and not event
        if event:
            E_sent, d_sent = E, d
    assert min(etas) >= 0.0 and max(etas) > 0.0
    assert held_back > 0


@pytest.mark.parametrize("kind", ["relative", "dynamic"])
def test_closed_loop_single_run_and_batch_agree(kind):
    """Experiment 2's scenario (10 s) with the trigger, three drawn starts: the Monte Carlo batch
    counts the transmissions of each run as ``etsmc.simulate`` of the same draw does, fewer than
    every-step sampling's, and the run tracks."""
    sc = short(kind).replace(montecarlo={"vary": [
        {"key": "robot.initial_pose", "dist": "disc_pose", "radius": 0.3, "low": -0.5,
         "high": 0.5}]})
    check_variations(sc, sc.name)
    runs, seed = 3, 7
    _, out = run_batch(sc.model_dump_json(), 0, runs, seed)
    base = _listify(sc.model_dump(mode="json"))
    steps = sc.simulation.n_steps + 1
    for r in range(runs):
        data, _ = sample(sc, base, r, seed)
        one = etsmc.Scenario.model_validate({k: v for k, v in data.items() if k != "montecarlo"})
        res = run(one)
        m = run_metrics(res, one.metrics)
        assert res.ok and out[r, COL_STATUS] == 0
        assert m["transmissions"] == int(res.event.sum()) == out[r, COL_METRICS + TX]
        assert 10 < m["transmissions"] < steps / 10
        assert m["position_error"] < 0.1 * m["initial_position_error"]  # it converges
    every = run(short("every_step"))
    assert int(every.event.sum()) == steps


@pytest.mark.parametrize("kind", ["relative", "dynamic"])
def test_cli_check_and_run(kind, tmp_path):
    sc = short(kind)
    path = tmp_path / f"{kind}.toml"
    path.write_text(scenario_toml(kind))
    p = cli("check", str(path))
    assert p.returncode in (0, 4), p.stderr
    assert "Traceback" not in p.stderr and "internal error" not in p.stderr
    assert "exp2_proposed_et" in p.stdout
    p = cli("run", str(path), "--out", str(tmp_path / "out"), "--no-figures", "--quiet")
    assert p.returncode == 0, p.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["transmissions"]["events"] == int(run(sc).event.sum())
    bad = tmp_path / "bad.toml"
    bad.write_text(scenario_toml(kind, "sigma = 1.5\n"))
    p = cli("run", str(bad), "--out", str(tmp_path / "bad"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "trigger.sigma" in p.stderr and "1.5" in p.stderr


def scenario_toml(kind: str, extra: str = "") -> str:
    """Experiment 2's shipped file, 10 s, with ``[trigger] kind = KIND`` (and ``extra`` lines)."""
    from importlib import resources

    text = (resources.files("etsmc") / "scenarios" / "exp2_proposed_et.toml").read_text()
    head, _, rest = text.partition("[trigger]")
    _, _, tail = rest.partition("[metrics]")
    head = head.replace("duration = 60.0", "duration = 10.0")
    tail = tail.replace("steady_start = 30.0", "steady_start = 8.0")
    return f'{head}[trigger]\nkind = "{kind}"\n{extra}\n[metrics]{tail}'


def test_the_dynamic_triggers_euler_row_in_etsmc_check():
    """The condition under which forward Euler keeps eta >= 0 without the projection is a row of
    etsmc check (the component's own conditions), failing on a coarse step."""
    import etsmc
    from etsmc.checks import check

    sc = etsmc.load_scenario("exp2_proposed_et").replace(**{"trigger": {"kind": "dynamic"}})
    row = next(r for r in check(sc).rows if r.key == "trigger.dynamic.euler")
    assert row.holds is True and row.values["value"] == pytest.approx(0.002 * (0.1 + 1 / 0.3))
    coarse = sc.replace(**{"trigger.theta": 0.001})
    assert "trigger.dynamic.euler" in [r.key for r in check(coarse).violated]
