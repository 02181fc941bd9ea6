"""Convergence order of the fixed-step integrators against scipy's adaptive solver."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from etsmc.integrators import EULER, RK4, rk_step
from etsmc.plant import kinematics
from etsmc.signals import Signal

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
    for k in range(n):
        q = rk_step(q, V, k * dt, dt, tab.a, tab.b, tab.c, DIST.offset, DIST.amp, DIST.freq,
                    DIST.phase)
    return np.array(q)


@pytest.mark.parametrize("tab", [EULER, RK4], ids=lambda t: t.name)
def test_convergence_order(tab):
    ref = exact()
    ns = [20, 40, 80, 160]
    errs = [np.linalg.norm(integrate(tab, n) - ref) for n in ns]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert orders[-1] == pytest.approx(tab.order, abs=0.15)
