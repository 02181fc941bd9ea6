"""The one argument checker (etsmc.arguments) and a property test over every Python API that uses
it: drawn invalid arguments are refused with one line naming the argument, and the object
refusing them is unchanged (its next valid call gives what it would have given)."""

from __future__ import annotations

import contextlib
import copy
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import etsmc
from etsmc import arguments
from etsmc.arguments import ArgumentError
from etsmc.online import Tracker

SETTINGS = settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])

# -- values that are never a valid number, a vector of n numbers, a flag ---------------------

NON_NUMBERS = st.one_of(
    st.sampled_from([math.nan, -math.nan, math.inf, -math.inf, np.float64(math.nan)]),
    st.booleans(), st.text(max_size=5), st.none(), st.just([1.0]), st.just({"a": 1}),
    st.just(np.zeros(2)), st.just(1 + 2j), st.just(object()))


def bad_vectors(n: int, nonfinite: bool = True):
    """Anything but ``n`` finite real numbers of shape ``(n,)`` (but ``n`` real numbers some of
    which are not finite, without ``nonfinite``: a tracker's state may hold those)."""
    finite = st.floats(-1e6, 1e6)
    wrong_length = st.integers(0, 8).filter(lambda m: m != n).flatmap(
        lambda m: st.lists(finite, min_size=m, max_size=m))
    with_bad = st.tuples(st.lists(finite, min_size=n, max_size=n), st.integers(0, n - 1),
                         st.sampled_from([math.nan, math.inf, -math.inf])).map(
        lambda a: [*a[0][:a[1]], a[2], *a[0][a[1] + 1:]])
    return st.one_of(
        wrong_length, *([with_bad] if nonfinite else []), st.text(max_size=4), st.none(),
        st.just({"x": 1}),
        st.lists(st.booleans(), min_size=n, max_size=n).map(np.array),
        st.lists(finite, min_size=n, max_size=n).map(lambda v: np.array(v)[None, :]),
        st.lists(finite, min_size=n, max_size=n).map(lambda v: [str(x) for x in v]),
        st.just([[1.0, 2.0], [3.0]]), st.just(np.full(n, 1 + 1j)))


def invalid_flat(v, n: int) -> bool:
    """``v`` is refused after python-control's ``np.asarray(v).reshape(-1)`` (which it applies
    before the system sees an input or a state, and which fails on its own for ragged lists)."""
    try:
        a = np.asarray(v).reshape(-1)
    except (TypeError, ValueError):
        return False
    return a.size != n or a.dtype.kind not in "fiu" or not np.isfinite(a).all()


def assert_one_line(exc: BaseException, name: str) -> None:
    text = str(exc)
    assert "\n" not in text, text
    assert text.startswith(f"{name}: "), text


# -- the checker itself ----------------------------------------------------------------------

def test_messages_name_the_argument_the_value_and_the_range():
    cases = [
        (lambda: arguments.number(math.nan, "dt", gt=0.0, unit="s"),
         "dt: expected a finite number > 0 (s), got nan"),
        (lambda: arguments.number(True, "v_max", gt=0.0), "v_max: expected a finite number > 0, "
                                                          "got True (a boolean)"),
        (lambda: arguments.number(2.0, "x", ge=0.0, lt=1.0),
         "x: expected a finite number in [0, 1), got 2.0"),
        (lambda: arguments.integer(-1, "state", key="k"),
         "state: k must be an integer in [0, 2**53], got -1"),
        (lambda: arguments.integer(1.5, "state", key="k"),
         "state: k must be an integer in [0, 2**53], got 1.5"),
        (lambda: arguments.vector([1.0, 2.0, 3.0], 2, "action"),
         "action: expected shape (2,), got shape (3,)"),
        (lambda: arguments.vector([math.nan, 0.0], 2, "action", labels=("v", "omega")),
         "action: non-finite value nan at index 0 (v) in [nan, 0.0]"),
        (lambda: arguments.vector("ab", 2, "pose"),
         "pose: expected numbers of shape (2,), got 'ab' (a string)"),
        (lambda: arguments.array(np.zeros(3, bool), "q", (3,)),
         "q: expected numbers of shape (3,), got dtype bool"),
        (lambda: arguments.flag(1, "checks"), "checks: expected True or False, got 1"),
        (lambda: arguments.choice("fast", "engine", ("compiled", "reference")),
         "engine: expected one of 'compiled', 'reference', got 'fast' (a string)"),
    ]
    for call, message in cases:
        with pytest.raises(ArgumentError) as info:
            call()
        assert str(info.value) == message
    assert issubclass(ArgumentError, ValueError)


def test_valid_values_come_back_in_plain_form():
    assert arguments.number(np.float32(0.5), "x") == 0.5
    assert arguments.number(math.inf, "max_error", gt=0.0, allow_inf=True) == math.inf
    assert arguments.integer(3.0, "k") == 3 and type(arguments.integer(np.int64(3), "k")) is int
    assert arguments.vector(np.array([1, 2]), 2, "v") == (1.0, 2.0)
    assert arguments.array([[1, 2]], "a", (None, 2)).dtype == np.float64


@given(x=NON_NUMBERS)
def test_number_refuses_every_non_number(x):
    with pytest.raises(ArgumentError) as info:
        arguments.number(x, "dt", gt=0.0)
    assert_one_line(info.value, "dt")


@given(x=bad_vectors(3))
def test_vector_refuses_everything_but_three_finite_numbers(x):
    with pytest.raises(ArgumentError) as info:
        arguments.vector(x, 3, "pose")
    assert_one_line(info.value, "pose")


# -- the Tracker ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tracker_state():
    tr = Tracker.from_scenario("exp1_case1")
    for k in range(3):
        tr.step(k * 0.01, (-1.0, -1.0, 0.0))
    return tr.state()


def _tracker(state):
    tr = Tracker.from_scenario("exp1_case1")
    tr.restore(copy.deepcopy(state))
    return tr


def _same_next_step(tr, state):
    """``tr`` steps exactly as a tracker restored from ``state`` does."""
    ref = _tracker(state)
    assert tr.state() == ref.state()
    assert tr.step(0.03, (-0.9, -1.0, 0.05)) == ref.step(0.03, (-0.9, -1.0, 0.05))


@SETTINGS
@given(which=st.sampled_from(["t", "pose", "ref"]), data=st.data())
def test_tracker_step_refuses_drawn_arguments(tracker_state, which, data):
    tr = _tracker(tracker_state)
    args = {"t": 0.03, "pose": (-0.9, -1.0, 0.05), "ref": None}
    if which == "t":
        args["t"] = data.draw(st.one_of(NON_NUMBERS, st.floats(-10.0, 0.02)))
    elif which == "pose":
        args["pose"] = data.draw(bad_vectors(3))
    else:
        args["ref"] = data.draw(bad_vectors(7).filter(lambda v: v is not None))
    with pytest.raises(ValueError) as info:
        tr.step(**args)
    assert_one_line(info.value, which)
    _same_next_step(tr, tracker_state)


STATE_ENTRIES = {
    "k": st.one_of(st.integers(max_value=-1), st.integers(min_value=2**53 + 1),
                   st.floats(0.5, 100.0).filter(lambda v: not v.is_integer()), NON_NUMBERS),
    "t_prev": st.one_of(NON_NUMBERS.filter(lambda v: v is not None), st.just(None)),
    "mem": bad_vectors(10, nonfinite=False),
    "pend": bad_vectors(2, nonfinite=False),
    "pend_flag": st.one_of(st.just([1]), st.just(["true"]), st.just([True, False]), st.none()),
    "past_horizon_told": st.one_of(st.integers(), st.text(max_size=3), st.none()),
    "observer": bad_vectors(9, nonfinite=False),
    "format": st.one_of(st.text(max_size=8), st.none()),
    "config": st.one_of(st.text(max_size=8), st.none()),
}


@SETTINGS
@given(key=st.sampled_from(sorted(STATE_ENTRIES)), data=st.data(),
       through_json=st.booleans())
def test_restore_refuses_a_drawn_state_and_changes_nothing(tracker_state, key, data,
                                                           through_json):
    tr = _tracker(tracker_state)
    bad = copy.deepcopy(tracker_state)
    bad[key] = data.draw(STATE_ENTRIES[key])
    if through_json:
        with contextlib.suppress(TypeError, ValueError):  # a value JSON cannot hold stays as is
            bad = json.loads(json.dumps(bad))
    with pytest.raises(ValueError) as info:
        tr.restore(bad)
    assert_one_line(info.value, "state")
    _same_next_step(tr, tracker_state)


@SETTINGS
@given(data=st.data())
def test_restore_vector_refuses_a_drawn_vector(tracker_state, data):
    tr = _tracker(tracker_state)
    v = tr.state_vector()
    kind = data.draw(st.sampled_from(["shape", "k", "t_prev", "flag", "type"]))
    if kind == "shape":
        bad = np.zeros(len(v) + data.draw(st.sampled_from([-1, 1, 5])))
    elif kind == "type":
        bad = data.draw(st.one_of(st.text(max_size=3), st.none(), st.just([v.tolist()])))
    else:
        bad = v.copy()
        i = {"k": 0, "t_prev": 1, "flag": 12 + 2}[kind]  # delay 0: pend (2), then the flag
        bad[i] = data.draw({"k": st.sampled_from([-1.0, 0.5, math.nan, 2.0**60]),
                            "t_prev": st.sampled_from([math.nan, math.inf]),
                            "flag": st.sampled_from([0.5, 2.0, math.nan])}[kind])
    with pytest.raises(ValueError) as info:
        tr.restore_vector(bad)
    assert_one_line(info.value, "vec")
    _same_next_step(tr, tracker_state)


@given(dt=st.one_of(NON_NUMBERS, st.floats(max_value=0.0)),
       max_error=st.one_of(st.none(), st.sampled_from([math.nan, -1.0, 0.0, "1"])))
def test_from_components_names_dt_and_max_error(dt, max_error):
    with pytest.raises(ValueError) as info:
        Tracker.from_components(dt)
    assert_one_line(info.value, "dt")
    if max_error is not None:
        with pytest.raises(ValueError) as info:
            Tracker.from_components(0.01, max_error=max_error)
        assert_one_line(info.value, "max_error")


@settings(max_examples=20)
@given(which=st.sampled_from(["scenario", "engine", "checks"]), data=st.data())
def test_simulate_refuses_drawn_arguments(which, data):
    args = {"scenario": etsmc.load_scenario("exp1_case1"), "engine": "compiled",
            "checks": False}
    args[which] = data.draw({"scenario": st.one_of(st.none(), st.integers(), st.just({})),
                             "engine": st.one_of(st.text(max_size=4), st.none(), st.booleans()),
                             "checks": st.one_of(st.integers(), st.text(max_size=3),
                                                 st.none())}[which])
    with pytest.raises(ValueError) as info:
        etsmc.simulate(**args)
    assert_one_line(info.value, which)


# -- the Gymnasium environment and policy -------------------------------------------------

gym = pytest.importorskip("gymnasium")


@pytest.fixture(scope="module")
def env_parts():
    from etsmc.interop.gym import TrackingEnv

    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.5})
    return TrackingEnv, sc


def _env_after_two_steps(TrackingEnv, sc):
    env = TrackingEnv(sc)
    env.reset(seed=3)
    env.step(np.array([0.5, 0.1]))
    env.step(np.array([0.6, 0.0]))
    return env


@SETTINGS
@given(action=bad_vectors(2))
def test_env_step_refuses_a_drawn_action_and_changes_nothing(env_parts, action):
    TrackingEnv, sc = env_parts
    env, ref = _env_after_two_steps(TrackingEnv, sc), _env_after_two_steps(TrackingEnv, sc)
    with pytest.raises(ValueError) as info:
        env.step(action)
    assert_one_line(info.value, "action")
    a, b = env.step(np.array([0.4, 0.2])), ref.step(np.array([0.4, 0.2]))
    assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]


@SETTINGS
@given(which=st.sampled_from(["v_max", "omega_max", "effort_weight", "transmission_cost",
                              "start_spread", "render_mode", "scenario"]), data=st.data())
def test_env_constructor_refuses_drawn_arguments(env_parts, which, data):
    TrackingEnv, sc = env_parts
    if which == "render_mode":
        value = data.draw(st.one_of(st.text(max_size=6).filter(
            lambda s: s not in ("human", "rgb_array")), st.integers(), st.booleans()))
    elif which == "scenario":
        value = data.draw(st.one_of(st.none(), st.integers(), st.just([1])))
    elif which in ("v_max", "omega_max"):
        value = data.draw(st.one_of(NON_NUMBERS, st.floats(max_value=0.0)))
    else:
        value = data.draw(st.one_of(NON_NUMBERS, st.floats(max_value=-1e-9)))
    with pytest.raises(ValueError) as info:
        TrackingEnv(**{"scenario": sc, which: value})
    assert_one_line(info.value, which)


@SETTINGS
@given(pose=bad_vectors(3), options_type=st.booleans())
def test_env_reset_refuses_a_drawn_start_and_keeps_the_episode(env_parts, pose, options_type):
    TrackingEnv, sc = env_parts
    env, ref = _env_after_two_steps(TrackingEnv, sc), _env_after_two_steps(TrackingEnv, sc)
    options = [1, 2] if options_type else {"initial_pose": pose}
    with pytest.raises(ValueError) as info:
        env.reset(seed=1, options=options)
    assert_one_line(info.value, "options")
    a, b = env.step(np.array([0.4, 0.2])), ref.step(np.array([0.4, 0.2]))
    assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]


@SETTINGS
@given(obs=bad_vectors(13))
def test_policy_refuses_a_drawn_observation(obs):
    from etsmc.interop.gym import TrackerPolicy

    policy = TrackerPolicy("exp1_case1")
    with pytest.raises(ValueError) as info:
        policy(obs)
    assert_one_line(info.value, "obs")
    assert policy.tracker.steps == 0


# -- the python-control systems ------------------------------------------------------------

ct = pytest.importorskip("control")


@pytest.fixture(scope="module")
def systems():
    from etsmc.interop.control import controller, plant

    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.5})
    ctrl, pl = controller(sc), plant(sc)
    x = ctrl._rhs(0.0, ctrl.x0, np.array([-1.0, -1.0, 0.0]))  # a state after one step
    return {"controller": (ctrl, x, 3), "plant": (pl, pl.x0, 2),
            "continuous plant": (plant(sc, continuous=True), pl.x0, 2)}


@SETTINGS
@given(which=st.sampled_from(["controller", "plant", "continuous plant"]),
       arg=st.sampled_from(["u", "x", "t"]), fn=st.sampled_from(["dynamics", "output"]),
       data=st.data())
def test_control_systems_refuse_drawn_arguments(systems, which, arg, fn, data):
    sys, x, nu = systems[which]
    args = {"t": 0.01, "x": x, "u": np.full(nu, 0.1)}
    if arg == "u":
        args["u"] = data.draw(bad_vectors(nu).filter(lambda v: invalid_flat(v, nu)))
    elif arg == "x":
        if which == "controller":  # the tracker's state: its count, time and flags are checked
            bad = np.array(x)
            i, value = data.draw(st.sampled_from([(0, math.nan), (0, -1.0), (0, 0.5),
                                                  (1, math.nan), (1, math.inf), (14, 0.5)]))
            bad[i] = value
            args["x"] = data.draw(st.one_of(st.just(bad), st.just(np.zeros(len(x) + 1))))
        else:
            args["x"] = data.draw(bad_vectors(len(x)).filter(lambda v: invalid_flat(v, len(x))))
    else:
        args["t"] = data.draw(st.one_of(st.sampled_from([math.nan, math.inf, "0.1", None]),
                                        *([st.floats(1.0, 1e6)] if which == "plant" else [])))
    before = sys.x0.copy()
    with pytest.raises(ValueError) as info:
        getattr(sys, fn)(args["t"], args["x"], args["u"])
    # python-control reshapes x and u before the system sees them: its own errors are not ours
    assert_one_line(info.value, arg)
    assert np.array_equal(sys.x0, before)
