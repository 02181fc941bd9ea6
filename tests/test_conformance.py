"""Conformance of every registered controller, observer and trigger with its contract."""

import numpy as np
import pytest

from etsmc.config import Scenario
from etsmc.controllers import CONTROLLERS
from etsmc.observers import OBSERVERS
from etsmc.surface import SurfaceParams
from etsmc.triggers import TRIGGERS

SURF = SurfaceParams()
E = np.array([0.3, -0.2, 0.1])
REF = np.array([0.0, 0.0, 0.0, 0.7, 0.6, 0.0, 0.0])


def frozen(*arrays):
    copies = [a.copy() for a in arrays]
    return lambda: all(np.array_equal(a, c) for a, c in zip(arrays, copies))


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_contract(name):
    ctrl = CONTROLLERS[name]()
    p = ctrl.pack(SURF)
    assert p.dtype == np.float64 and p.ndim == 1
    x = ctrl.initial_state(SURF, E, REF)
    assert x.dtype == np.float64 and x.ndim == 1
    d_hat = np.array([0.05, -0.02])
    unchanged = frozen(p, x, E, REF, d_hat)
    V, x1 = ctrl.compute(p, x, 1.0, 0.01, E, REF, d_hat)
    s = ctrl.surface(p, x1, E, REF)
    assert V.shape == (2,) and s.shape == (2,) and x1.shape == x.shape
    assert np.all(np.isfinite(V)) and np.all(np.isfinite(s))
    assert unchanged()
    V2, _ = ctrl.compute(p, x, 1.0, 0.01, E, REF, d_hat)
    assert np.array_equal(V, V2)  # deterministic


@pytest.mark.parametrize("name", sorted(OBSERVERS))
def test_observer_contract(name):
    obs = OBSERVERS[name]()
    p = obs.pack(SURF)
    z = obs.initial_state(SURF, E, REF)
    assert p.dtype == np.float64 and z.dtype == np.float64 and z.ndim == 1
    unchanged = frozen(p, z, E, REF)
    d_hat, r = obs.estimate(p, z, 0.5, E, REF)
    assert d_hat.shape == (2,) and r.shape == (2,) and np.all(np.isfinite(d_hat))
    z1 = obs.advance(p, z, 0.5, E, REF, np.array([0.7, 0.6]), 0.01)
    assert z1.shape == z.shape and np.all(np.isfinite(z1))
    assert unchanged()


@pytest.mark.parametrize("name", sorted(TRIGGERS))
def test_trigger_contract(name):
    trig = TRIGGERS[name]()
    p, w = trig.pack(0.01), trig.initial_state()
    unchanged = frozen(p, w)
    event, w1 = trig.check(p, w, 0.1, E, np.zeros(2), E, np.zeros(2))
    assert isinstance(event, bool) and w1.shape == w.shape
    assert unchanged()


def test_every_registered_kind_is_a_scenario_choice():
    for section, registry in (("controller", CONTROLLERS), ("observer", OBSERVERS),
                              ("trigger", TRIGGERS)):
        for name in registry:
            sc = Scenario.model_validate({section: {"kind": name}})
            assert getattr(sc, section).name == name
