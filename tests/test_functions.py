"""Scalar functions (2.5)-(2.11), (3.5), (A.2)-(A.5), sat: hand-worked values and properties."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from etsmc.functions import (
    SWITCH_BOUNDARY_LAYER,
    SWITCH_SIGN,
    SWITCH_TANH,
    alpha_coefficients,
    dpi,
    f,
    pi_,
    psi,
    psi_coefficients,
    sat,
    switch,
    wrap_angle,
)

xis = st.floats(0.05, 0.95)
alpha3s = st.floats(0.1, 10.0)


def components(xi, alpha3):
    """f_1, f_2, f_3 and their derivatives written from (2.7)-(2.9), independent of etsmc."""
    a1, a2, a3, a4, a5 = alpha_coefficients(xi, alpha3)
    f1 = lambda x: -(a2 / xi**2 + a5) * x**2 + (a2 * (2 / xi + 1) + a4 * a5) * x
    f2 = lambda x: a2 * (x + 1) + a1 * math.sin(x) ** 2
    f3 = lambda x: a3 * x ** (2 / 3)
    d1 = lambda x: -2 * (a2 / xi**2 + a5) * x + a2 * (2 / xi + 1) + a4 * a5
    d2 = lambda x: a2 + a1 * math.sin(2 * x)
    d3 = lambda x: 2 / 3 * a3 * x ** (-1 / 3)
    return (f1, f2, f3), (d1, d2, d3)


def test_alpha_hand_values():
    # Closed forms of (2.11) evaluated by hand for alpha_3 = 1, xi = 0.5.
    a1, a2, a3, a4, a5 = alpha_coefficients(0.5, 1.0)
    den = 6 * math.sin(2) - 3 * math.sin(1) ** 2  # 3.33164...
    assert a1 == pytest.approx(1 / den)
    assert a1 == pytest.approx(0.3001593, rel=1e-6)  # 1 / 3.331633
    assert a2 == pytest.approx(0.3937326, rel=1e-6)  # 1.311768 / 3.331633
    assert a3 == 1.0
    # article notes, item 2: both negative for xi = 0.5, product positive.
    assert a4 < 0 and a5 < 0 and a4 * a5 > 0
    # (2.11)'s own approximations 0.30 alpha_3 and 0.39 alpha_3, and alpha_3 > alpha_2 > alpha_1.
    assert round(a1, 2) == 0.30 and round(a2, 2) == 0.39
    assert a3 > a2 > a1 > 0


@given(xis, alpha3s)
def test_conditions_2_10_hold(xi, alpha3):
    (f1, f2, f3), (d1, d2, d3) = components(xi, alpha3)
    assert f1(xi) == pytest.approx(f2(xi), rel=1e-9, abs=1e-12)
    assert d1(xi) == pytest.approx(d2(xi), rel=1e-9, abs=1e-12)
    assert f2(1.0) == pytest.approx(f3(1.0), rel=1e-12)
    assert d2(1.0) == pytest.approx(d3(1.0), rel=1e-12)


@given(xis, alpha3s, st.floats(-5, 5))
def test_f_matches_components_and_psi_is_odd(xi, alpha3, x):
    c = psi_coefficients(xi, alpha3)
    (f1, f2, f3), _ = components(xi, alpha3)
    ax = abs(x)
    expected = f1(ax) if ax < xi else (f2(ax) if ax < 1 else f3(ax))
    assert f(x, c) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert psi(-x, c) == -psi(x, c)
    assert psi(0.0, c) == 0.0


@given(xis, alpha3s)
def test_psi_and_derivative_continuous_at_joins(xi, alpha3):
    c = psi_coefficients(xi, alpha3)
    h = 1e-10
    lip = 2 * alpha3 / xi**2  # (A.5): bound of |Pi'|, so a continuous Pi moves by <= 2 h lip
    for j in (xi, 1.0, -xi, -1.0):
        assert psi(j - h, c) == pytest.approx(psi(j + h, c), abs=4 * h * 2 * alpha3 / xi + 1e-12)
        assert pi_(j - h, c) == pytest.approx(pi_(j + h, c), abs=4 * h * lip + 1e-9)


@given(xis, alpha3s, st.floats(-4, 4).filter(lambda x: abs(x) > 1e-3))
def test_pi_is_derivative_of_psi(xi, alpha3, x):
    c = psi_coefficients(xi, alpha3)
    h = 1e-7
    fd = (psi(x + h, c) - psi(x - h, c)) / (2 * h)
    # Central difference: O(h^2) where Psi is smooth, O(h L_Pi) across a join where Pi' jumps.
    assert pi_(x, c) == pytest.approx(fd, rel=1e-6, abs=h * 2 * alpha3 / xi**2 + 1e-7)


@given(xis, alpha3s, st.floats(-4, 4).filter(lambda x: abs(x) > 1e-3))
def test_dpi_is_derivative_of_pi_a4(xi, alpha3, x):
    c = psi_coefficients(xi, alpha3)
    if min(abs(abs(x) - xi), abs(abs(x) - 1.0)) < 1e-4:
        return  # Pi' jumps at the joins (A.4 is piecewise)
    h = 1e-6
    fd = (pi_(x + h, c) - pi_(x - h, c)) / (2 * h)
    assert dpi(x, c) == pytest.approx(fd, rel=1e-4, abs=1e-5)


@given(xis, alpha3s, st.floats(0, 1, exclude_max=True))
def test_property_1(xi, alpha3, u):
    c = psi_coefficients(xi, alpha3)
    a1 = c[1]
    x = xi + u * (1 - xi)
    assert f(x, c) >= a1
    assert f(-x, c) >= a1


@given(xis, alpha3s, st.floats(-10, 10))
def test_f_nonnegative(xi, alpha3, x):
    assert f(x, psi_coefficients(xi, alpha3)) >= 0.0


@given(st.floats(0.2, 0.95), alpha3s, st.floats(-10, 10))
def test_bounds_a5(xi, alpha3, x):
    # (A.5): sup |Pi| = 2 alpha_3 / xi and L_Pi = sup |Pi'| = 2 alpha_3 / xi^2.
    c = psi_coefficients(xi, alpha3)
    assert abs(pi_(x, c)) <= 2 * alpha3 / xi * (1 + 1e-12)
    assert abs(dpi(x, c)) <= 2 * alpha3 / xi**2 * (1 + 1e-12)


@settings(max_examples=200)
@given(st.floats(0.01, 5), st.floats(0.01, 2), st.floats(-3, 3))
def test_sat_remark_2(k, iota, x):
    assert sat(-x, k, iota) == -sat(x, k, iota)
    assert abs(sat(x, k, iota)) <= 1.0
    assert sat(0.0, k, iota) == 0.0
    assert sat(iota * (1 - 1e-9), k, iota) == pytest.approx(1.0, abs=1e-6)
    assert sat(-iota * (1 - 1e-9), k, iota) == pytest.approx(-1.0, abs=1e-6)


def test_sat_slope_and_monotone():
    k, iota = 0.1, 0.1
    h = 1e-7
    assert (sat(h, k, iota) - sat(-h, k, iota)) / (2 * h) == pytest.approx(k / (2 * iota**2))
    xs = np.linspace(-0.2, 0.2, 4001)
    ys = [sat(x, k, iota) for x in xs]
    assert np.all(np.diff(ys) >= 0)


def test_switching_functions():
    assert switch(0.3, SWITCH_SIGN, 0.1) == 1.0
    assert switch(-1e-9, SWITCH_SIGN, 0.1) == -1.0
    assert switch(0.02, SWITCH_BOUNDARY_LAYER, 0.05) == pytest.approx(0.4)
    assert switch(-0.2, SWITCH_BOUNDARY_LAYER, 0.05) == -1.0
    assert switch(0.05, SWITCH_TANH, 0.05) == pytest.approx(math.tanh(1.0))


@given(st.floats(-50, 50))
def test_wrap_angle(x):
    y = wrap_angle(x)
    assert -math.pi < y <= math.pi
    assert math.cos(y) == pytest.approx(math.cos(x), abs=1e-9)
    assert math.sin(y) == pytest.approx(math.sin(x), abs=1e-9)


def test_alpha_rejects_bad_parameters():
    with pytest.raises(ValueError, match="xi"):
        alpha_coefficients(1.0, 1.0)
    with pytest.raises(ValueError, match="alpha3"):
        alpha_coefficients(0.5, 0.0)


def test_f_inverse_where_the_bracket_is_the_root():
    """f(x) = alpha_3 x^(2/3) from x = 1 on, so (y / alpha_3)^1.5 is the root itself: the old
    bracket ended there and brentq saw no sign change (a drawn scenario ended as an internal
    error)."""
    from etsmc.functions import f, psi_coefficients
    from etsmc.surface import SurfaceParams
    from etsmc.theory import f_inverse

    s = SurfaceParams()
    c = psi_coefficients(s.xi, s.alpha3)
    for x in (1.0, 2.0, 8.0, 27.0, 1e6):
        y = s.alpha3 * x ** (2.0 / 3.0)
        assert f(f_inverse(y, s), c) == pytest.approx(y, rel=1e-12)
