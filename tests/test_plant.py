"""Kinematics (2.1), error (2.2), error dynamics (2.4), reference, signals."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from etsmc.plant import error_dynamics, kinematics, posture_error
from etsmc.reference import Reference
from etsmc.signals import Signal

angles = st.floats(-3.0, 3.0)
vals = st.floats(-2.0, 2.0)


def test_posture_error_hand_worked():
    # Case 2 of Experiment 1: q(0) = (-1.5, -2, pi/4), q_r(0) = 0.
    E = posture_error((-1.5, -2.0, math.pi / 4), np.zeros(3))
    r = math.sqrt(0.5)
    assert E == pytest.approx([r * 1.5 + r * 2.0, -r * 1.5 + r * 2.0, -math.pi / 4])


def test_heading_error_wrapped():
    E = posture_error((0.0, 0.0, -3.0), np.array([0.0, 0.0, 3.5]))
    assert E[2] == pytest.approx(6.5 - 2 * math.pi)


@given(vals, vals, angles, vals, vals, angles, vals, vals, vals, vals, st.floats(0.1, 1), vals)
def test_error_dynamics_match_finite_difference(x, y, th, xr, yr, thr, v, w, d1, d2, vr, wr):
    """(2.4) is the time derivative of (2.2) along (2.1) and the reference unicycle."""
    q, qr = np.array([x, y, th]), np.array([xr, yr, thr])
    V, d = (v, w), (d1, d2)
    qdot = np.array(kinematics(tuple(q), V, d))
    qrdot = np.array([vr * math.cos(thr), vr * math.sin(thr), wr])
    h = 1e-6
    Ep = np.array(posture_error(tuple(q + h * qdot), qr + h * qrdot))
    Em = np.array(posture_error(tuple(q - h * qdot), qr - h * qrdot))
    fd = (Ep - Em) / (2 * h)
    fd[2] = math.remainder(Ep[2] - Em[2], 2 * math.pi) / (2 * h)
    Edot = error_dynamics(posture_error(tuple(q), qr), V, d, vr, wr)
    assert Edot == pytest.approx(fd, rel=1e-5, abs=1e-5)


def test_reference_circle_closed_form_against_solver():
    v, w = Signal.from_channels([(0.7, [])]), Signal.from_channels([(0.6, [])])
    ref = Reference(np.zeros(3), v, w)
    t = np.linspace(0, 20, 201)
    closed = ref.sample(t)
    sol = solve_ivp(lambda tt, q: [0.7 * np.cos(q[2]), 0.7 * np.sin(q[2]), 0.6], (0, 20),
                    [0, 0, 0], t_eval=t, rtol=1e-12, atol=1e-12, method="DOP853")
    assert closed[:, :3] == pytest.approx(sol.y.T, abs=1e-9)
    # A circle of radius v / w = 7/6 m centred at (0, 7/6).
    assert np.hypot(closed[:, 0], closed[:, 1] - 7 / 6) == pytest.approx(7 / 6)
    assert np.all(closed[:, 3] == 0.7) and np.all(closed[:, 4] == 0.6)
    assert np.all(closed[:, 5:] == 0.0)


def test_reference_time_varying_velocities():
    v = Signal.from_channels([(0.5, [(0.2, 1.0, 0.0)])])
    w = Signal.from_channels([(0.3, [(0.1, 0.5, 0.3)])])
    ref = Reference(np.array([1.0, -1.0, 0.5]), v, w)
    t = np.linspace(0, 10, 1001)
    out = ref.sample(t)
    dt = t[1] - t[0]
    # The sampled pose obeys the unicycle equations (central differences).
    dx = np.gradient(out[:, 0], dt)[1:-1]
    assert dx == pytest.approx((out[:, 3] * np.cos(out[:, 2]))[1:-1], abs=1e-3)
    assert out[:, 6] == pytest.approx(0.05 * np.cos(0.5 * t + 0.3))


@given(st.floats(0, 50))
def test_signal_rate_is_derivative(t):
    sig = Signal.from_channels([(0.0, [(0.2, 0.5, 0.0)]),
                                (0.1, [(0.2, 1.0, 0.0), (0.3, 0.5, math.pi / 2)])])
    h = 1e-6
    fd = (sig.value(t + h) - sig.value(t - h)) / (2 * h)
    assert sig.rate(t) == pytest.approx(fd, abs=1e-7)
    assert sig.values(np.array([t]))[0] == pytest.approx(sig.value(t))
    # (4.7): d_2 = 0.2 sin t + 0.3 cos 0.5 t.
    assert sig.value(t)[1] == pytest.approx(0.1 + 0.2 * math.sin(t) + 0.3 * math.cos(0.5 * t))
    assert np.all(np.abs(sig.value(t)) <= sig.bound() + 1e-12)
