"""The Monte Carlo batch's shortcuts compute what the long way computes.

A run's scenario is the nominal one with only its varied sections re-validated
(``Scenario.with_sections``), its loop repacks only those sections (``build_loop(like=...)``), and
the batch's metric kernels skip work (the steady-state window found at once, no temporaries, the
square root of a maximum): each is checked here against the general path, across the schema
where a strategy can draw it, and the batch's outcomes against single runs of the same draws.
"""

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import TypeAdapter
from strategies import scenarios

import etsmc
from etsmc.config import Scenario, ScenarioError
from etsmc.engine import Loop
from etsmc.metrics import METRICS, M, run_metrics
from etsmc.metrics.kernels import abs_max_k, steady_index_k, window_max_k
from etsmc.montecarlo import (
    COL_METRICS,
    COL_STATUS,
    STATUS_DEGRADED,
    _listify,
    run_batch,
    sample,
)
from etsmc.simulate import _PACKED, build_loop

SECTIONS = ("robot", "disturbance", "surface", "observer", "controller", "trigger", "channel",
            "sensor", "actuator", "plant", "metrics")


# --------------------------------------------------------------------------- with_sections

@settings(max_examples=60)
@given(a=scenarios(max_steps=2000), b=scenarios(max_steps=2000),
       take=st.sets(st.sampled_from(SECTIONS), min_size=1))
def test_with_sections_is_replace(a, b, take):
    """Sections of one drawn scenario put into another: the same scenario as ``replace`` (or the
    same one-line error), and the sections not replaced are the very same objects."""
    base = Scenario.model_validate(a)
    other = Scenario.model_validate(b)
    texts = {s: json.dumps(_plain(getattr(other, s))) for s in take}
    try:
        expected = base.replace(**{s: json.loads(t) for s, t in texts.items()})
    except ScenarioError as exc:
        with pytest.raises(ScenarioError) as got:
            base.with_sections(**texts)
        assert str(got.value).split(": ", 1)[1] == str(exc).split(": ", 1)[1]
        return
    new = base.with_sections(**texts)
    assert new == expected
    for s in Scenario.model_fields:
        if s not in take:
            assert getattr(new, s) is getattr(base, s)


def _plain(obj):
    """A section as the plain data a file holds."""
    return TypeAdapter(type(obj)).dump_python(obj, mode="json")


def test_with_sections_bad_input_one_line():
    sc = etsmc.load_scenario("exp1_case1")
    cases = {"robot": ('{"initial_pose": [1, 0]}', "robot.initial_pose must be an array of 3"),
             "surface": ('{"xi": 1.5}', "surface.xi must satisfy 0 < xi < 1, got 1.5"),
             "channel": ('{"delay_steps": 100000}', "channel.delay_steps must satisfy"),
             "bogus": ("{}", "bogus is not a key of a scenario")}
    for section, (text, fragment) in cases.items():
        with pytest.raises(ScenarioError) as exc:
            sc.with_sections(**{section: text})
        assert fragment in str(exc.value) and "\n" not in str(exc.value)


# --------------------------------------------------------------------------- build_loop(like=)

def _same_loop(a: Loop, b: Loop) -> None:
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), name
        elif hasattr(x, "__dataclass_fields__") and not hasattr(x, "model_dump"):
            for f in x.__dataclass_fields__:
                assert np.array_equal(getattr(x, f), getattr(y, f)), f"{name}.{f}"
        else:
            assert x == y, name


@settings(max_examples=60)
@given(a=scenarios(max_steps=2000), b=scenarios(max_steps=2000),
       take=st.sets(st.sampled_from(_PACKED), min_size=1))
def test_build_loop_like_repacks_what_differs(a, b, take):
    """A loop built ``like`` another scenario's is the loop built from scratch, whichever
    sections differ."""
    base = Scenario.model_validate(a)
    other = Scenario.model_validate(b)
    try:
        new = base.with_sections(**{s: json.dumps(_plain(getattr(other, s))) for s in take})
    except ScenarioError:
        return  # the sections do not go together (e.g. a delay longer than this run)
    loop0 = build_loop(base)
    # the reference table is reused only on the same reference and grid (build_loop's contract)
    reuse = loop0.ref if not ({"simulation", "reference"} & take) else None
    _same_loop(build_loop(new, reference=reuse, like=(base, loop0)), build_loop(new))


def test_build_loop_like_reuses_the_packs_of_shared_sections():
    sc = etsmc.load_scenario("mc_exp1_robustness")
    loop0 = build_loop(sc)
    new = sc.with_sections(robot='{"initial_pose": [1.0, 2.0, 0.5]}')
    lp = build_loop(new, reference=loop0.ref, like=(sc, loop0))
    assert lp.controller_p is loop0.controller_p and lp.noise is loop0.noise
    assert lp.observer_z0 is not loop0.observer_z0  # s_hat(0) follows the initial pose
    assert np.array_equal(lp.q0, [1.0, 2.0, 0.5])


# --------------------------------------------------------------------------- metric kernels

@settings(max_examples=300)
@given(dt=st.floats(1e-6, 10.0), n=st.integers(0, 5000),
       start=st.floats(-10.0, 1e5) | st.sampled_from([0.0, 30.0, math.inf, math.nan]))
def test_steady_index_is_the_first_sample_of_the_window(dt, n, start):
    naive = next((k for k in range(n) if k * dt >= start - 1e-12), n)
    assert steady_index_k(dt, n, start) == naive


@settings(max_examples=200)
@given(e=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=1,
                  max_size=40), dt=st.sampled_from([0.01, 0.1, 1.0]),
       start=st.floats(0.0, 50.0))
def test_max_kernels_agree_with_numpy(e, dt, start):
    e = np.array(e)
    with np.errstate(invalid="ignore", over="ignore"):
        assert np.array_equal(abs_max_k(e, 0, False), np.max(np.abs(e)), equal_nan=True)
        k = steady_index_k(dt, len(e), start)
        window = np.abs(e[np.arange(len(e)) * dt >= start - 1e-12])
        expected = np.max(window) if window.size else math.nan
        assert np.array_equal(window_max_k(e, k), expected, equal_nan=True)


# --------------------------------------------------------------------------- batch = single runs

def test_batch_outcomes_are_the_single_runs_numbers():
    """Every metric of the batch, for a study varying five sections, is what a single run of the
    same draw gives (``etsmc.simulate`` then ``etsmc.metrics.run_metrics``), to the last bit, and
    agrees with definitions written out here with numpy."""
    sc = _many_sections()
    runs = 6
    _, out = run_batch(sc.model_dump_json(), 0, runs, 11)
    base = _listify(sc.model_dump(mode="json"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for run in range(runs):
            data, _ = sample(sc, base, run, 11)
            run_sc = etsmc.Scenario.model_validate(data)
            r = etsmc.simulate(run_sc)
            assert r.status == "ok"
            assert out[run, COL_STATUS] == (0.0 if r.status == "ok" else STATUS_DEGRADED)
            single = run_metrics(r, run_sc.metrics)
            for m in METRICS:
                want = math.nan if single[m.key] is None else single[m.key]
                got = out[run, COL_METRICS + M._fields.index(m.key)]
                assert np.array_equal(got, want, equal_nan=True), (run, m.key, got, want)
            # the definitions, written out independently of the reducer
            late = r.t >= run_sc.metrics.steady_start - 1e-12
            pos = np.hypot(r.E[:, 0], r.E[:, 1])
            assert single["position_error"] == pytest.approx(np.max(pos[late]), rel=1e-14)
            assert single["energy"] == pytest.approx(
                np.sum(np.hypot(r.V[:-1, 0], r.V[:-1, 1])) * r.dt, rel=1e-12)
            assert single["energy_applied"] == pytest.approx(
                np.sum(np.hypot(r.V_applied[:-1, 0], r.V_applied[:-1, 1])) * r.dt, rel=1e-12)
            assert single["iae_x"] == pytest.approx(np.trapezoid(np.abs(r.E[:, 0]), r.t),
                                                    rel=1e-12)
            assert single["peak_v"] == np.max(np.abs(r.V[:, 0]))
            assert single["transmissions"] == np.sum(r.event)
            differs = np.any(np.abs(r.V_applied[:-1] - r.V[:-1])
                             > 1e-12 * (1 + np.abs(r.V[:-1])), axis=1)
            assert single["time_saturated"] == pytest.approx(np.sum(differs) * r.dt, abs=1e-12)
    assert np.any(out[:runs, COL_METRICS + M.time_saturated] > 0.0)  # the limit acted in a run


def _many_sections() -> Scenario:
    return etsmc.parse_scenario("""
name = "many_sections"
[simulation]
duration = 8.0
[robot]
initial_pose = [-0.5, -0.5, 0.0]
[reference]
v = { constant = 0.7 }
omega = { constant = 0.6 }
[disturbance]
d1 = { sinusoids = [ { amplitude = 0.2, frequency = 0.5 } ] }
[actuator]
kind = "limited"
v_max = 1.0
omega_max = 2.0
[metrics]
steady_start = 4.0
[montecarlo]
[[montecarlo.vary]]
key = "robot.initial_pose"
dist = "disc_pose"
radius = 1.0
low = -1.0
high = 1.0
[[montecarlo.vary]]
key = "disturbance.d1.sinusoids.0.amplitude"
dist = "uniform"
mode = "scale"
low = 0.0
high = 2.0
[[montecarlo.vary]]
key = "surface.xi"
dist = "uniform"
low = 0.3
high = 0.7
[[montecarlo.vary]]
key = "controller.k"
dist = "loguniform"
low = 0.5
high = 2.0
[[montecarlo.vary]]
key = "actuator.v_max"
dist = "uniform"
low = 0.8
high = 1.5
""")
