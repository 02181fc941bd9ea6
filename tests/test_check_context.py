"""``etsmc check`` as the concatenation of what the components contribute (etsmc.conditions): a
plug-in reads the observer's estimation bounds and the controller's gains from the context, in
the fixed role order, and is told by a row when nobody provides them; the check and the Monte
Carlo judge ask components for capabilities, never what kind they are.

Expected bounds are derived here (Case 1's hand values of tests/test_checks.py), not read back
from the package."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from test_checks import B_BAR, DELTA_BAR, GAMMA_PROOF, GAMMA_STATEMENT
from test_components import SlowKanayama

import etsmc
from etsmc import components
from etsmc.checks import Row, check
from etsmc.components import register
from etsmc.triggers.periodic import Periodic

SRC = Path(etsmc.__file__).parent


def gamma_condition(self, ctx) -> list[Row]:
    """A plug-in controller's condition ``k_x > gamma_i`` for the observer's residual set
    ``gamma`` (every reading kept in ``values``), and a row saying so when no observer bound
    exists (a made-up rule, for the test)."""
    if ctx.estimation is None:
        return [Row("slow_kanayama.gamma", "k_x dominates gamma", "(test)", "k_x > gamma_i",
                    "no estimation bound from the observer: not evaluated", None)]
    by = {r: (list(big), list(gam)) for r, (big, gam) in ctx.estimation.by_reading.items()}
    gam = ctx.estimation.default[1]
    return [Row("slow_kanayama.gamma", "k_x dominates gamma", "(test)", f"k_x > {max(gam):g}",
                f"k_x = {self.k_x:g}", bool(self.k_x > max(gam)), values={"by_reading": by})]


@pytest.fixture
def reader(monkeypatch):
    """tests/test_components.py's plug-in controller (plain Python), with the condition above."""
    register(SlowKanayama, replace=True)
    monkeypatch.setattr(SlowKanayama, "conditions", gamma_condition, raising=False)
    return SlowKanayama


def case1(**changes) -> etsmc.Scenario:
    return etsmc.load_scenario("exp1_case1").replace(**changes)


def keyed(report) -> dict[str, Row]:
    return {r.key: r for r in report.rows}


def test_a_plugin_controller_reads_the_adaptive_observers_estimation_bounds(reader):
    """Theorem 1's (3.20)-(3.21) of Case 1, derived by hand: ``gamma = (Gamma_1 + b_bar
    Gamma_2, Gamma_2)`` under the proof's reading (the default, first) and the statement's.
    Before: the controller's ``conditions`` got the bounds alone (no estimation: it raised)."""
    rows = keyed(check(case1(controller={"kind": "slow_kanayama", "k_x": 60.0})))
    got = rows["slow_kanayama.gamma"].values["by_reading"]
    assert list(got) == ["proof", "statement"]
    for reading, big in (("proof", GAMMA_PROOF), ("statement", GAMMA_STATEMENT)):
        np.testing.assert_allclose(got[reading][0], big, rtol=1e-12)
        np.testing.assert_allclose(got[reading][1], [big[0] + B_BAR * big[1], big[1]],
                                   rtol=1e-12)
    gamma1 = GAMMA_PROOF[0] + B_BAR * GAMMA_PROOF[1]
    assert gamma1 < 60.0 and rows["slow_kanayama.gamma"].holds is True
    small = keyed(check(case1(controller={"kind": "slow_kanayama", "k_x": 1.0})))
    assert small["slow_kanayama.gamma"].holds is False  # the condition can fail
    # its row takes the controller's place: after the observer's, before the sampled loop's
    keys = list(rows)
    assert keys.index("theorem2.chi") < keys.index("slow_kanayama.gamma") < keys.index(
        "discrete.observer_euler")
    assert "controller.slow_kanayama" not in rows  # not "no conditions"


def test_without_an_observer_the_estimation_bound_is_delta_bar(reader):
    """Remark 3: with no observer the estimation error is ``Delta``, so ``Gamma = gamma =
    Delta_bar = (delta_11 + b_bar delta_12, delta_12)``, one entry (no reading)."""
    rows = keyed(check(case1(controller={"kind": "slow_kanayama"}, observer={"kind": "none"})))
    got = rows["slow_kanayama.gamma"].values["by_reading"]
    assert list(got) == ["-"]
    np.testing.assert_allclose(got["-"][0], DELTA_BAR, rtol=1e-12)
    np.testing.assert_allclose(got["-"][1], DELTA_BAR, rtol=1e-12)
    assert "theorem1.none" in rows


def test_an_observer_without_a_bound_leaves_a_clear_row(reader):
    """do1 gives no a priori residual set: the observer's row says the conditions needing
    gamma are not evaluated, and the plug-in says it has nothing to compare."""
    rows = keyed(check(case1(controller={"kind": "slow_kanayama"}, observer={"kind": "do1"})))
    assert rows["theorem1.other"].holds is None
    assert "not evaluated" in rows["slow_kanayama.gamma"].actual and rows["slow_kanayama.gamma"].holds is None
    bd = check(case1(observer={"kind": "do1"})).bounds
    assert bd["gamma"] is None and bd["r_bar"] is None


def test_a_component_reads_the_controllers_event_triggered_gains(monkeypatch):
    """A trigger's ``conditions`` sees (3.42)'s gains and the bound of the command when the
    controller is the event-triggered law, the bound alone for (3.29), nothing for a baseline
    (the context's ``command`` is ``None``). Before: the context did not exist."""
    seen = []

    def conditions(self, ctx):
        seen.append(ctx.command)
        return []

    monkeypatch.setattr(Periodic, "conditions", conditions, raising=False)
    periodic = {"kind": "periodic", "period": 0.05}
    check(case1(trigger=periodic, controller={"kind": "proposed_et", "beta2": 2.5, "beta3": 4.0,
                                              "k_s": 1.5}))
    gains = seen[-1].event_gains
    assert (gains.beta2, gains.beta3, gains.k_s) == (2.5, 4.0, 1.5)
    v_bar, w_bar = seen[-1].sup(0.0)
    assert v_bar > 0.0 and w_bar > 0.0 and math.isfinite(v_bar)
    check(case1(trigger=periodic))
    assert seen[-1].event_gains is None and seen[-1].sup is not None
    check(case1(trigger=periodic, controller={"kind": "kanayama"}))
    assert seen[-1] is None


def test_a_plugins_contribution_that_raises_is_named_in_one_line(monkeypatch):
    from etsmc.observers import Do1Observer

    def broken(self, ctx):
        raise KeyError("gamma")

    monkeypatch.setattr(Do1Observer, "estimation", broken, raising=False)
    with pytest.raises(etsmc.ScenarioError, match=r"observer kind 'do1': estimation\(bounds\) "
                       r"raised KeyError") as exc:
        check(case1(observer={"kind": "do1"}))
    assert "\n" not in str(exc.value)


def test_no_switchboard_on_component_classes_or_kind_names():
    """checks.py and montecarlo.py never test a shipped component's class or its kind's name
    for theory (STYLE.md: a report never asks isinstance or compares a kind's name). Before:
    isinstance(obs, AdaptiveObserver), NullObserver, ctrl.name in (...), trig.name != ..."""
    classes = {components.get(role, kind).__name__ for role in components.ROLES
               if role != "reference" for kind in components.kinds(role)}
    for path in (SRC / "checks.py", SRC / "montecarlo.py"):
        text = path.read_text()
        named = sorted(c for c in classes if re.search(rf"\b{c}\b", text))
        assert not named, (path.name, named)
        compared = re.findall(r"\.(?:name|kind)\s*(?:==|!=|in\b|not in\b)", text)
        assert not compared, (path.name, compared)


def test_the_monte_carlo_judge_reads_the_observers_declared_level(monkeypatch):
    """The batch judges an adaptive gain's runaway against the level the observer declares
    (``adaptive_level``), as a single run does: with a level far below any gain every finished
    run is degraded in both. Before: the batch tested isinstance(observer, AdaptiveObserver) and
    computed the level itself, so a declared level was ignored."""
    import warnings

    from etsmc.montecarlo import STATUS_DEGRADED, _listify, run_batch, sample
    from etsmc.observers import AdaptiveObserver

    sc = etsmc.load_scenario("mc_exp1_robustness").replace(
        **{"simulation.duration": 10.0, "metrics.steady_start": 5.0})  # converged: not degraded
    _, out = run_batch(sc.model_dump_json(), 0, 3, 5)
    assert not np.any(out[:, 0] == STATUS_DEGRADED)
    monkeypatch.setattr(AdaptiveObserver, "adaptive_level",
                        lambda self, delta_bar: np.full(2, 1e-9), raising=False)
    _, low = run_batch(sc.model_dump_json(), 0, 3, 5)
    assert np.all(low[:, 0] == STATUS_DEGRADED)
    base = _listify(sc.model_dump(mode="json"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        single = etsmc.simulate(etsmc.Scenario.model_validate(sample(sc, base, 0, 5)[0]))
    assert single.status == "degraded"
