"""Conformance of every registered controller, observer and trigger with its contract.

Each component's kernels are called with the contract's argument types, checked for shapes,
purity (inputs unchanged) and determinism, and compiled for the compiled engine's signature of
their role; the compiled kernel must return what the plain Python function returns.
"""

import numpy as np
import pytest

from etsmc import compiled
from etsmc._kernel import python_function
from etsmc.config import Scenario
from etsmc.controllers import CONTROLLERS
from etsmc.observers import OBSERVERS
from etsmc.surface import SurfaceParams
from etsmc.triggers import TRIGGERS

SURF = SurfaceParams()
E = (0.3, -0.2, 0.1)
REF = np.array([0.0, 0.0, 0.0, 0.7, 0.6, 0.0, 0.0])
D_HAT = (0.05, -0.02)


def frozen(*arrays):
    copies = [a.copy() for a in arrays]
    return lambda: all(np.array_equal(a, c) for a, c in zip(arrays, copies))


def pair(v):
    return isinstance(v, tuple) and len(v) == 2 and all(isinstance(float(x), float) for x in v)


def flat(v) -> np.ndarray:
    """Every number of a (nested) tuple / array output, in order."""
    if isinstance(v, (tuple, list)):
        return np.concatenate([flat(x) for x in v]) if v else np.zeros(0)
    return np.atleast_1d(np.asarray(v, dtype=float)).ravel()


def roles_agree(role, fn, *args):
    """The kernel compiled for its role returns what the plain Python function returns."""
    if not compiled.available():
        pytest.skip("numba not available")
    want = flat(python_function(fn)(*args))
    got = flat(compiled.typed(fn, role)(*args))
    assert want.shape == got.shape
    assert np.allclose(want, got, rtol=1e-12, atol=1e-14, equal_nan=True)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_contract(name):
    ctrl = CONTROLLERS[name]()
    p = ctrl.pack(SURF)
    assert p.dtype == np.float64 and p.ndim == 1
    x = ctrl.initial_state(SURF, np.array(E), REF)
    assert x.dtype == np.float64 and x.ndim == 1
    unchanged = frozen(p, x, REF)
    V, s_c, x1 = ctrl.compute(p, x, 1.0, 0.01, E, REF, D_HAT)
    s = ctrl.surface(p, x1, E, REF)
    assert pair(V) and pair(s) and x1.shape == x.shape
    assert np.allclose(s_c, s, rtol=1e-14, atol=0)  # compute reports the same sliding variable
    assert np.all(np.isfinite(V)) and np.all(np.isfinite(s))
    assert unchanged()
    V2, _, _ = ctrl.compute(p, x, 1.0, 0.01, E, REF, D_HAT)
    assert V == V2  # deterministic
    roles_agree(0, ctrl.compute, p, x, 1.0, 0.01, E, REF, D_HAT)
    roles_agree(1, ctrl.surface, p, x1, E, REF)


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
    if compiled.available():
        out_py, out_nb = np.zeros_like(z), np.zeros_like(z)
        want = python_function(obs.estimate)(p, z, 0.5, E, REF, 0.01, out_py)
        got = compiled.typed(obs.estimate, 2)(p, z, 0.5, E, REF, 0.01, out_nb)
        assert np.allclose(flat(want), flat(got), equal_nan=True, rtol=1e-12)
        assert np.allclose(out_py, out_nb, rtol=1e-12, atol=1e-14)
        b_py, b_nb = z_pre.copy(), z_pre.copy()
        python_function(obs.commit)(p, b_py, (0.7, 0.6), 0.01)
        compiled.typed(obs.commit, 3)(p, b_nb, (0.7, 0.6), 0.01)
        assert np.allclose(b_py, b_nb, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", sorted(TRIGGERS))
def test_trigger_contract(name):
    trig = TRIGGERS[name]()
    p, w = trig.pack(0.01, SURF), trig.initial_state()
    assert p.dtype == np.float64 and w.dtype == np.float64
    unchanged = frozen(p, w)
    event, w1 = trig.check(p, w, 0.1, E, (0.0, 0.0), E, (0.0, 0.0), REF)
    assert isinstance(bool(event), bool) and w1.shape == w.shape
    assert unchanged()
    roles_agree(4, trig.check, p, w, 0.1, E, (0.0, 0.0), E, (0.0, 0.0), REF)


def test_every_registered_kind_is_a_scenario_choice():
    for section, registry in (("controller", CONTROLLERS), ("observer", OBSERVERS),
                              ("trigger", TRIGGERS)):
        for name in registry:
            sc = Scenario.model_validate({section: {"kind": name}})
            assert getattr(sc, section).name == name
