"""Conformance of every registered controller, observer and trigger with its contract.

Each component's kernels are called with the contract's argument types, checked for shapes,
purity (inputs unchanged but the state each role owns) and determinism; through the compiled
engine's dispatch kernels (:mod:`etsmc.dispatch`, with the component's code) they must return what
the plain Python function returns.
"""

import numpy as np
import pytest

from etsmc import dispatch
from etsmc._kernel import JIT, python_function
from etsmc.actuators import ACTUATORS
from etsmc.config import Scenario
from etsmc.controllers import CONTROLLERS
from etsmc.observers import OBSERVERS
from etsmc.plants import COMPILED_PLANTS
from etsmc.sensors import SENSORS
from etsmc.surface import SurfaceParams
from etsmc.triggers import TRIGGERS

SURF = SurfaceParams()
E = (0.3, -0.2, 0.1)
REF = np.array([0.0, 0.0, 0.0, 0.7, 0.6, 0.0, 0.0])
D_HAT = (0.05, -0.02)


def frozen(*arrays):
    copies = [a.copy() for a in arrays]
    return lambda: all(np.array_equal(a, c) for a, c in zip(arrays, copies, strict=True))


def pair(v):
    return isinstance(v, tuple) and len(v) == 2 and all(isinstance(float(x), float) for x in v)


def flat(v) -> np.ndarray:
    """Every number of a (nested) tuple / array output, in order."""
    if isinstance(v, (tuple, list)):
        return np.concatenate([flat(x) for x in v]) if v else np.zeros(0)
    return np.atleast_1d(np.asarray(v, dtype=float)).ravel()


def dispatch_agrees(dispatcher, table, fn, *args, state=None):
    """The compiled dispatch kernel at ``fn``'s code returns (and leaves in ``state``, the array
    the kernel updates in place) what the plain Python function does."""
    if not JIT:
        pytest.skip("numba not available")
    code = table.index(fn)
    copies = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    want = flat(python_function(fn)(*args))
    got = flat(dispatcher(code, *copies))
    assert want.shape == got.shape
    assert np.allclose(want, got, rtol=1e-12, atol=1e-14, equal_nan=True)
    if state is not None:
        assert np.allclose(args[state], copies[state], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_contract(name):
    ctrl = CONTROLLERS[name]()
    p = ctrl.pack(SURF)
    assert p.dtype == np.float64 and p.ndim == 1
    x0 = ctrl.initial_state(SURF, np.array(E), REF)
    assert x0.dtype == np.float64 and x0.ndim == 1
    x = x0.copy()
    unchanged = frozen(p, REF)
    V, s_c, x1 = ctrl.compute(p, x, 1.0, 0.01, E, REF, D_HAT)
    assert x1 is x  # the state is updated in place
    s = ctrl.surface(p, x1, E, REF)
    assert pair(V) and pair(s) and x1.shape == x0.shape
    assert np.allclose(s_c, s, rtol=1e-14, atol=0)  # compute reports the same sliding variable
    assert np.all(np.isfinite(V)) and np.all(np.isfinite(s))
    assert unchanged()
    V2, _, x2 = ctrl.compute(p, x0.copy(), 1.0, 0.01, E, REF, D_HAT)
    assert V == V2 and np.array_equal(x1, x2)  # deterministic
    dispatch_agrees(dispatch.controller_compute, dispatch.COMPUTE, ctrl.compute, p, x0.copy(),
                    1.0, 0.01, E, REF, D_HAT, state=1)
    dispatch_agrees(dispatch.controller_surface, dispatch.SURFACE, ctrl.surface, p, x1, E, REF)


@pytest.mark.parametrize("name", sorted(OBSERVERS))
def test_observer_contract(name):
    obs = OBSERVERS[name]()
    p = obs.pack(SURF)
    z = obs.initial_state(SURF, np.array(E), REF)
    assert p.dtype == np.float64 and z.dtype == np.float64 and z.ndim == 1
    unchanged = frozen(p, z, REF)
    z_pre = np.full_like(z, np.nan)
    d_hat, r = obs.estimate(p, z, 0.5, E, REF, 0.01, z_pre)
    assert pair(d_hat) and pair(r) and np.all(np.isfinite(d_hat))
    assert np.all(np.isfinite(z_pre))  # every entry of the output buffer is written
    assert unchanged()

    def commit(V):
        buf = z_pre.copy()
        out = obs.commit(p, buf, V, 0.01)
        assert out is buf or np.shares_memory(out, buf) or out.size == 0  # completed in place
        return buf

    z1 = commit((0.7, 0.6))
    assert z1.shape == z.shape and np.all(np.isfinite(z1))
    # The command enters linearly: two commits differ by dt times the input term.
    unit = commit((1.0, 0.0)) - commit((0.0, 0.0))
    assert np.allclose(commit((1.7, 0.6)) - z1, unit, rtol=1e-9, atol=1e-15)
    dispatch_agrees(dispatch.observer_estimate, dispatch.ESTIMATE, obs.estimate, p, z, 0.5, E,
                    REF, 0.01, np.zeros_like(z), state=6)
    dispatch_agrees(dispatch.observer_commit, dispatch.COMMIT, obs.commit, p, z_pre.copy(),
                    (0.7, 0.6), 0.01, state=1)


@pytest.mark.parametrize("name", sorted(TRIGGERS))
def test_trigger_contract(name):
    trig = TRIGGERS[name]()
    p, w = trig.pack(0.01, SURF), trig.initial_state()
    assert p.dtype == np.float64 and w.dtype == np.float64
    unchanged = frozen(p)
    event, w1 = trig.check(p, w.copy(), 0.1, E, (0.0, 0.0), E, (0.0, 0.0), REF)
    assert isinstance(bool(event), bool) and w1.shape == w.shape
    assert unchanged()
    dispatch_agrees(dispatch.trigger_check, dispatch.CHECK, trig.check, p, w.copy(), 0.1, E,
                    (0.0, 0.0), E, (0.0, 0.0), REF, state=1)


def test_every_kernel_has_its_own_code():
    """Each dispatch table lists distinct kernels, and every registered component's kernels are
    in the tables (the engine can run every combination)."""
    for table in dispatch.ROLES.values():
        assert len(set(map(id, table))) == len(table)
    for c in CONTROLLERS.values():
        for o in OBSERVERS.values():
            for t in TRIGGERS.values():
                assert len(dispatch.codes(c, o, t)) == dispatch.N_CODES
    for sen in SENSORS.values():
        for act in ACTUATORS.values():
            for plant in COMPILED_PLANTS.values():
                kc = dispatch.codes(CONTROLLERS["proposed"], OBSERVERS["adaptive"],
                                    TRIGGERS["every_step"], sen, act, plant)
                assert kc[5:] == (dispatch.MEASURE.index(sen.measure),
                                  dispatch.APPLY.index(act.apply), dispatch.STEP.index(plant.step))


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_sensor_contract(name):
    sen = SENSORS[name]()
    p, w = sen.pack(0.01), sen.initial_state(np.array([0.1, 0.2, 0.3]))
    assert p.dtype == np.float64 and w.dtype == np.float64
    q = (0.4, -0.2, 0.1)
    qm = sen.measure(p, w.copy(), 0, q, (0.0, 0.0, 0.0))
    assert np.allclose(qm, q)  # default parameters: no noise, no quantisation
    dispatch_agrees(dispatch.sensor_measure, dispatch.MEASURE, sen.measure, p, w.copy(), 3, q,
                    (0.5, -1.0, 2.0), state=1)


@pytest.mark.parametrize("name", sorted(ACTUATORS))
def test_actuator_contract(name):
    act = ACTUATORS[name]()
    p, w = act.pack(0.01), act.initial_state()
    assert p.dtype == np.float64 and w.dtype == np.float64 and p[0] in (0.0, 1.0, 2.0)
    V = (0.7, -0.4)
    assert np.allclose(act.apply(p, w.copy(), 1.0, V, 0.01), V)  # default: no limit, no fault
    dispatch_agrees(dispatch.actuator_apply, dispatch.APPLY, act.apply, p, w.copy(), 1.0, V,
                    0.01, state=1)


@pytest.mark.parametrize("name", sorted(COMPILED_PLANTS))
def test_plant_contract(name):
    from etsmc.integrators import RK4

    plant = COMPILED_PLANTS[name]()
    p, x = plant.pack(), plant.initial_state(np.array([0.0, 0.0, 0.0]))
    assert p.dtype == np.float64 and x.dtype == np.float64 and x.shape[0] >= 3
    dist = np.zeros((2, 2, 4))
    scratch = np.empty((4, 5))
    a, b = plant.step, dispatch.plant_step
    x1, x2 = x.copy(), x.copy()
    a(p, x1, (0.5, 0.2), 0.01, RK4.a, RK4.b, dist, 0, scratch)
    b(dispatch.STEP.index(plant.step), p, x2, (0.5, 0.2), 0.01, RK4.a, RK4.b, dist, 0, scratch)
    assert np.array_equal(x1, x2) and np.all(np.isfinite(x1)) and x1[0] > 0.0


def test_every_registered_kind_is_a_scenario_choice():
    for section, registry in (("controller", CONTROLLERS), ("observer", OBSERVERS),
                              ("trigger", TRIGGERS), ("sensor", SENSORS),
                              ("actuator", ACTUATORS), ("plant", COMPILED_PLANTS)):
        for name in registry:
            sc = Scenario.model_validate({section: {"kind": name}})
            assert getattr(sc, section).name == name
