"""Convergence order of the fixed-step integrators against scipy's adaptive solver."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from etsmc.integrators import EULER, RK4, rk_step
from etsmc.plant import kinematics
from etsmc.signals import Signal, sample_stages

DIST = Signal.from_channels([(0.1, [(0.3, 1.3, 0.2)]), (0.05, [(0.4, 0.7, 0.0)])])
V = (0.8, 0.5)
Q0 = np.array([0.2, -0.1, 0.3])
T = 4.0


def exact():
    sol = solve_ivp(lambda t, q: kinematics(tuple(q), V, tuple(DIST.value(t))), (0, T), Q0,
                    method="DOP853",
                    rtol=1e-13, atol=1e-13)
    return sol.y[:, -1]


def integrate(tab, n):
    dt = T / n
    q = tuple(Q0)
    d = sample_stages(dt, tab.c, DIST.offset, DIST.amp, DIST.freq, DIST.phase,
                      np.empty((2, n, len(tab.c))))
    scratch = np.empty((len(tab.b), 3))
    for k in range(n):
        q = rk_step(q, V, dt, tab.a, tab.b, d, k, scratch)
    return np.array(q)


@pytest.mark.parametrize("tab", [EULER, RK4], ids=lambda t: t.name)
def test_convergence_order(tab):
    ref = exact()
    ns = [20, 40, 80, 160]
    errs = [np.linalg.norm(integrate(tab, n) - ref) for n in ns]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert orders[-1] == pytest.approx(tab.order, abs=0.15)


@pytest.mark.parametrize("tab", [EULER, RK4], ids=lambda t: t.name)
def test_stage_samples_match_direct_evaluation(tab):
    """sample_stages (angle addition in blocks) equals sin() at every stage time to 1e-13 of the
    amplitude (phases up to 200 rad, where the time grid's own rounding is of that order), also
    when the grid does not end on a block boundary."""
    dt, n = 0.01, 3001
    sig = Signal.from_channels([(0.1, [(0.3, 1.3, 0.2), (2.0, 7.1, -1.0)]),
                                (-0.05, [(0.4, 0.7, 0.0)])])
    d = sample_stages(dt, tab.c, sig.offset, sig.amp, sig.freq, sig.phase,
                      np.empty((2, n, len(tab.c))))
    t = np.arange(n)[:, None] * dt + tab.c[None, :] * dt
    want = np.moveaxis(sig.values(t.ravel()).reshape(n, len(tab.c), 2), 2, 0)
    assert np.max(np.abs(d - want)) < 1e-13 * np.sum(np.abs(sig.amp))
