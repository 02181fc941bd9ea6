"""Baseline controllers (FSMC, FC) and observers (Do1, Do2): tracking, estimation, loops, guards."""

import math

import numpy as np
import pytest

from etsmc import load_scenario, simulate
from etsmc.components.contract import Context
from etsmc.controllers import CONTROLLERS
from etsmc.controllers.fc import FCController, fc_world_error
from etsmc.controllers.fsmc import FSMCController
from etsmc.functions import sig, sign
from etsmc.observers import OBSERVERS
from etsmc.surface import SurfaceParams

NO_DIST = {"d1": {}, "d2": {}}


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_controller_tracks_circle_without_disturbance(name):
    sc = load_scenario("exp1_case1").replace(controller={"kind": name}, observer={"kind": "none"},
                                             disturbance=NO_DIST)
    res = simulate(sc)
    assert res.ok
    late = res.t >= 50.0
    # FSMC keeps its literal sign: it chatters at about (k_1 + k_2) dt = 0.02.
    tol = 0.03 if name == "fsmc" else 1e-2
    assert np.max(np.abs(res.E[late])) < tol
    assert np.max(np.abs(res.E[late])) < 0.05 * np.max(np.abs(res.E[:, :2]))


TOL = {"adaptive": 1e-3, "do1": 0.05, "do2": 1e-3}
"""Do1's last layer integrates sign(e): a saw-tooth of about lambda_2 dt = 0.022 remains."""


@pytest.mark.parametrize("name", sorted(set(OBSERVERS) - {"none"}))
def test_every_observer_settles_on_constant_disturbance(name):
    sc = load_scenario("exp1_case1").replace(
        observer={"kind": name},
        disturbance={"d1": {"constant": 0.3}, "d2": {"constant": -0.2}})
    res = simulate(sc)
    assert res.ok
    late = res.t >= 20.0
    err = np.max(np.abs(res.d[late] - res.d_hat[late]), axis=0)
    assert np.all(err < TOL[name]), err


def test_null_observer_estimates_zero():
    res = simulate(load_scenario("exp1_case1").replace(observer={"kind": "none"}))
    assert np.all(res.d_hat == 0.0)


def _fsmc_483(E, ref, V, p):
    """Residual of (4.3) written with the printed matrices and F(omega) of (4.4)."""
    k1, k2, rho = p.k1, p.k2, p.rho
    Ex, Ey, Et = E
    vr, wr = ref[3], ref[4]
    den = abs(Ex) + rho
    H = np.array([[1, 0, 0], [-rho * sign(Ex) * math.atan(Ey) / den**2,
                              rho / (den * (1 + Ey**2)), 1]])
    HG = np.array([[-1, 0], [rho * sign(Ex) * math.atan(Ey) / den**2, -1]])
    w = V[1]
    F = np.array([w * Ey + vr * math.cos(Et), -w * Ex + vr * math.sin(Et), wr])
    xi = np.array([Ex, Et + rho / den * math.atan(Ey)])
    S = xi  # zero integral at the first call
    Phi = H @ F + k1 * np.sign(xi)
    return np.linalg.solve(HG, -k2 * np.sign(S) - Phi) - V


@pytest.mark.parametrize("E", [(0.5, 1.0, 0.2), (-1.2, 0.3, -0.4), (2.0, -1.5, 1.0)])
def test_fsmc_exact_loop_is_the_fixed_point_of_4_3(E):
    ctrl = FSMCController()
    ref = np.array([0, 0, 0, 0.7, 0.6, 0, 0])
    ctx = Context(dt=0.01, n_steps=1, surface=SurfaceParams(), E0=np.array(E), ref0=ref)
    p = ctrl.pack(ctx)
    V, _, _ = ctrl.compute(p, ctrl.initial_state(ctx), 0.0, 0.0, E, ref, (0.0, 0.0))
    # With omega equal to the computed one inside F, (4.3) returns the same command.
    assert _fsmc_483(E, ref, V, ctrl) == pytest.approx(np.zeros(2), abs=1e-12)


@pytest.mark.parametrize("E", [(0.5, 1.0, 0.2), (-1.2, 0.3, -0.4)])
@pytest.mark.parametrize("theta_r", [0.0, 1.3])
def test_fc_explicit_form_equals_4_5(E, theta_r):
    ctrl = FCController()
    p = ctrl.pack(Context(dt=0.01, n_steps=1, surface=SurfaceParams()))
    ref = np.array([0, 0, theta_r, 0.7, 0.6, 0, 0])
    V, _, _ = ctrl.compute(p, np.zeros(0), 0.0, 0.01, E, ref, (0.0, 0.0))
    E = np.array(E)
    th = theta_r - E[2]
    R = np.array([[math.cos(th), math.sin(th), 0], [-math.sin(th), math.cos(th), 0], [0, 0, 1]])
    e = np.array(fc_world_error(tuple(E), ref))
    assert R @ e == pytest.approx(E)  # e is the world-frame error
    w = V[1]
    Phi1p = np.array([[-1, 0, 0], [0, 0, -1]])
    Phi2 = np.array([w * E[1] + 0.7 * math.cos(E[2]), -w * E[0] + 0.7 * math.sin(E[2]), 0.6])
    Phi3 = np.array([[0, -w, 0], [w, 0, 0], [0, 0, 0]])
    sig_e = np.array([sig(v, 0.5) for v in e])
    V45 = Phi1p @ (R @ (-1.0 * sig_e - Phi3 @ e) - Phi2)
    assert V45 == pytest.approx(V, abs=1e-12)


def test_singular_input_matrix_stops_with_clear_status():
    # det(HG') = 1 + rho E_x / ((|E_x| + rho)(1 + E_y^2)) is in (0, 2); demanding more than 2
    # makes every step "singular", which exercises the guard end to end.
    sc = load_scenario("exp1_case1").replace(controller={"kind": "fsmc", "det_min": 5.0})
    res = simulate(sc)
    assert res.status == "singular"
    assert "fsmc" in res.message and "singular" in res.message
    assert len(res.t) == 1 and np.all(np.isnan(res.V))
