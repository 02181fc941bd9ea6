"""The sliding surface (3.1) and its derivative (3.2)-(3.4) against finite differences."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from etsmc.plant import error_dynamics
from etsmc.surface import (
    SurfaceParams,
    apply_b,
    apply_b_inverse,
    coefficient_b,
    drift,
    sliding_variable,
)

v = st.floats(-1.5, 1.5)


@given(v, v, st.floats(-3, 3), v, v, v, v, st.floats(0.1, 1.0), st.floats(0.2, 1.0),
       st.floats(-0.5, 0.5), st.floats(0.1, 0.9), st.floats(0.3, 3.0))
def test_s_dot_equals_3_2(Ex, Ey, Et, vv, w, d1, d2, vr, wr, dwr, xi, lam):
    """s' = J H + B V + P + B d (3.2) equals d/dt of (3.1) along (2.4) with omega_r' = dwr."""
    sp = SurfaceParams(xi=xi, lam=lam, alpha3=1.0).pack()
    E, V, d = (Ex, Ey, Et), (vv, w), (d1, d2)
    ref = np.array([0, 0, 0, vr, wr, 0.0, dwr])
    Edot = np.array(error_dynamics(E, V, d, vr, wr))
    h = 1e-6
    fd = (np.array(sliding_variable(tuple(np.array(E) + h * Edot), wr + h * dwr, sp))
          - np.array(sliding_variable(tuple(np.array(E) - h * Edot), wr - h * dwr, sp))) / (2 * h)
    b = coefficient_b(E, wr, sp)
    sdot = np.array(drift(E, ref, sp)) + np.array(apply_b(V, b)) + np.array(apply_b(d, b))
    # O(h L) finite-difference error where Pi has a kink (E_y = 0, +-xi, +-1).
    assert sdot == pytest.approx(fd, rel=1e-4, abs=1e-4)


@given(v, v, st.floats(-5, 5))
def test_b_inverse(u1, u2, b):
    u = (u1, u2)
    assert apply_b(apply_b_inverse(u, b), b) == pytest.approx(u, abs=1e-9)
    # det B = 1 (Remark 10): the matrix built column by column has unit determinant.
    B = np.column_stack([apply_b((1.0, 0.0), b), apply_b((0.0, 1.0), b)])
    assert np.linalg.det(B) == pytest.approx(1.0)


def test_sliding_variable_hand_worked():
    # Case 1: E(0) = (1, 1, 0); Psi(1) = f_3(1) = alpha_3 = 1, so s_1 = 1 - 1 * 0.6 * 1.
    s = sliding_variable((1.0, 1.0, 0.0), 0.6, SurfaceParams().pack())
    assert s == pytest.approx((0.4, 0.0))
    assert math.isclose(coefficient_b((1.0, 1.0, 0.0), 0.6, SurfaceParams().pack()),
                        1.0 + 0.6 * 1.0 * (2 / 3))
