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
from etsmc.metrics import differ_count_k, max_abs_k, max_steady_k, steady_index_k
from etsmc.montecarlo import (
    EXTRA_OUTCOMES,
    OUTCOMES,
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
    _same_loop(build_loop(new, reference=loop0.ref, like=(base, loop0)), build_loop(new))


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
        assert np.array_equal(max_abs_k(e), np.max(np.abs(e)), equal_nan=True)
        window = np.abs(e[np.arange(len(e)) * dt >= start - 1e-12])
        expected = np.max(window) if window.size else math.nan
        assert np.array_equal(max_steady_k(dt, e, start), expected, equal_nan=True)
        sq = e * e  # the batch's position error: the root of the largest square
        roots = np.sqrt(sq[np.arange(len(e)) * dt >= start - 1e-12])
        assert np.array_equal(math.sqrt(max_steady_k(dt, sq, start)),
                              np.max(roots) if roots.size else math.nan, equal_nan=True)


def test_differ_count_counts_rows():
    a = np.array([[0.0, 1.0], [2.0, 3.0], [np.nan, 0.0], [1.0, 1.0]])
    b = np.array([[0.0, 1.0], [2.0, 4.0], [np.nan, 0.0], [0.0, 1.0]])
    assert differ_count_k(a, b) == np.sum((a[:, 0] != b[:, 0]) | (a[:, 1] != b[:, 1])) == 3


# --------------------------------------------------------------------------- batch = single runs

def test_batch_outcomes_are_the_single_runs_numbers():
    """Every outcome of the batch, for a study varying five sections, is what ``etsmc.simulate``
    and the metric functions give for the same draw, to the last bit."""
    from etsmc.metrics import MetricsParams, error_metrics

    sc = _many_sections()
    runs = 6
    _, out = run_batch(sc.model_dump_json(), 0, runs, 11)
    base = _listify(sc.model_dump(mode="json"))
    m = MetricsParams(steady_start=sc.metrics.steady_start,
                      settle_fraction=sc.metrics.settle_fraction)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for run in range(runs):
            data, _ = sample(sc, base, run, 11)
            r = etsmc.simulate(etsmc.Scenario.model_validate(data))
            assert r.status == "ok"
            got = dict(zip(OUTCOMES + EXTRA_OUTCOMES, out[run], strict=False))
            ex, ey, et = (error_metrics(r.t, r.E[:, i], m) for i in range(3))
            pos = np.sqrt(r.E[:, 0] ** 2 + r.E[:, 1] ** 2)  # the batch's definition, not hypot
            want = {"status": 0.0 if r.status == "ok" else STATUS_DEGRADED,
                    "position_error": float(np.max(pos[r.t >= m.steady_start - 1e-12])),
                    "heading_error": et["max"], "settling_time_x": ex["settling_time"],
                    "settling_time_y": ey["settling_time"], "iae_x": ex["iae"],
                    "iae_y": ey["iae"], "iae_theta": et["iae"],
                    "energy": float(np.sum(np.hypot(r.V[:-1, 0], r.V[:-1, 1])) * r.dt),
                    "events": float(np.sum(r.event)),
                    "peak_v": float(np.max(np.abs(r.V[:, 0]))),
                    "peak_omega": float(np.max(np.abs(r.V[:, 1]))),
                    "time_saturated": r.dt * float(np.sum(np.any(r.V != r.V_applied, axis=1)))}
            for key, value in want.items():
                value = math.nan if value is None else value
                if key == "energy":  # summed in another order by numpy
                    assert got[key] == pytest.approx(value, rel=1e-12), (run, key)
                else:
                    assert np.array_equal(got[key], value, equal_nan=True), (run, key)
    assert np.any(out[:runs, 13] > 0.0)  # the velocity limit acted in some run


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
