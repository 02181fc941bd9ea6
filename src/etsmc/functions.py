"""Scalar functions of the design: ``f``, ``Psi``, ``Pi`` and the saturation ``sat``.

Equations (2.5)-(2.11), (3.5), (A.2)-(A.4) of the article and the smooth saturation of Section 3.1
in its corrected form (``docs/reproduction.md``, deviation D1).

The exponent ``gamma`` of ``f_3`` is fixed at 2/3 as in the article: the closed forms (2.11) of
``alpha_1``, ``alpha_2`` and the exponent ``-1/3`` of (3.5) are only valid for that value.

All piecewise functions take the coefficients ``c = [xi, alpha_1, alpha_2, alpha_3, alpha_4,
alpha_5]`` as an array of shape ``(6,)`` (:func:`psi_coefficients`) or a 6-tuple of floats (what
compiled callers pass, :func:`etsmc.surface.coefficients`), so that they can be called from
compiled code without Python objects. They are scalar functions, compiled once and called rather
than inlined (``inline=False``, see :func:`etsmc._kernel.kernel`).
"""

from __future__ import annotations

import math

import numpy as np

from etsmc._kernel import kernel

GAMMA = 2.0 / 3.0
"""Exponent of ``f_3`` (2.9); the article selects 2/3 and (2.11) assumes it."""


def alpha_coefficients(xi: float, alpha3: float) -> tuple[float, float, float, float, float]:
    """Coefficients ``alpha_1 .. alpha_5`` of ``f``, Eq. (2.11) (= (A.3)).

    Parameters
    ----------
    xi : float
        Inner breakpoint, ``0 < xi < 1``.
    alpha3 : float
        Free gain of ``f_3``, ``alpha3 > 0``.

    Returns
    -------
    tuple of float
        ``(alpha_1, alpha_2, alpha_3, alpha_4, alpha_5)``. ``alpha_4`` and ``alpha_5`` are both
        negative for ``xi = 0.5`` (their product is positive); this is what (2.11) gives.
    """
    if not 0.0 < xi < 1.0:
        raise ValueError(f"xi must lie in (0, 1), got {xi}")
    if not alpha3 > 0.0:
        raise ValueError(f"alpha3 must be > 0, got {alpha3}")
    den = 6.0 * math.sin(2.0) - 3.0 * math.sin(1.0) ** 2
    a1 = alpha3 / den
    a2 = (3.0 * math.sin(2.0) - 2.0 * math.sin(1.0) ** 2) / den * alpha3
    if xi >= 1e-4:
        s2, sx = math.sin(xi) ** 2, xi * math.sin(2.0 * xi)
        a4 = (2.0 * s2 - sx) / (s2 - sx) * xi
        a5 = (s2 - sx) / xi**2 * a1
    else:  # the same, divided by xi^2 first: s2 and sx underflow below xi of about 1e-154
        q2, qx = (math.sin(xi) / xi) ** 2, math.sin(2.0 * xi) / xi
        a4 = (2.0 * q2 - qx) / (q2 - qx) * xi
        a5 = (q2 - qx) * a1
    return a1, a2, alpha3, a4, a5


def psi_coefficients(xi: float, alpha3: float) -> np.ndarray:
    """Coefficient array ``[xi, alpha_1, ..., alpha_5]`` used by every kernel of this module."""
    return np.array([xi, *alpha_coefficients(xi, alpha3)], dtype=np.float64)


@kernel(inline=False)
def f(x: float, c: np.ndarray) -> float:
    """Piecewise magnitude ``f(x) >= 0``, Eqs. (2.6)-(2.9)."""
    xi, a1, a2, a3, a4, a5 = c[0], c[1], c[2], c[3], c[4], c[5]
    ax = abs(x)
    if ax < xi:
        return -(a2 / xi**2 + a5) * ax * ax + (a2 * (2.0 / xi + 1.0) + a4 * a5) * ax  # (2.7)
    if ax < 1.0:
        return a2 * (ax + 1.0) + a1 * math.sin(ax) ** 2  # (2.8)
    return a3 * ax**GAMMA  # (2.9)


@kernel(inline=False)
def psi(x: float, c: np.ndarray) -> float:
    """``Psi(x) = sign(x) f(x)``, Eq. (2.5)."""
    if x > 0.0:
        return f(x, c)
    if x < 0.0:
        return -f(x, c)
    return 0.0


@kernel(inline=False)
def pi_(x: float, c: np.ndarray) -> float:
    """``Pi(x) = dPsi/dx = f'(|x|)``, Eq. (3.5) (= (A.2)); an even function."""
    xi, a1, a2, a3, a4, a5 = c[0], c[1], c[2], c[3], c[4], c[5]
    ax = abs(x)
    if ax < xi:
        return -2.0 * (a2 / xi**2 + a5) * ax + a2 * (2.0 / xi + 1.0) + a4 * a5
    if ax < 1.0:
        return a1 * math.sin(2.0 * ax) + a2
    return GAMMA * a3 * ax ** (GAMMA - 1.0)


@kernel(inline=False)
def dpi(x: float, c: np.ndarray) -> float:
    """Derivative of ``Pi``, Eq. (A.4); zero at ``x = 0`` by the ``sign(y)`` factor."""
    xi, a1, a2, a3, a5 = c[0], c[1], c[2], c[3], c[5]
    ax = abs(x)
    sg = 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)
    if ax < xi:
        return sg * (-2.0 * (a2 / xi**2 + a5))
    if ax < 1.0:
        return sg * 2.0 * a1 * math.cos(2.0 * ax)
    return sg * GAMMA * (GAMMA - 1.0) * a3 * ax ** (GAMMA - 2.0)


@kernel(inline=False)
def sign(x: float) -> float:
    """The signum function, with ``sign(0) = 0``."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@kernel(inline=False)
def sat(x: float, k: float, iota: float) -> float:
    """Smooth saturation of Section 3.1 (after (3.6)), corrected form.

    ``sat(x) = tanh(k x / (2 (iota^2 - x^2)))`` for ``|x| < iota`` and ``sign(x)`` otherwise.

    Deviation D1 (``docs/reproduction.md``): the printed form ``2/(1+exp(-k x/(x^2-iota^2)))``
    tends to 0 at ``iota-`` and to 2 at ``-iota+``, contradicting Remark 2. The form used here
    equals ``2/(1+exp(-k x/(iota^2-x^2))) - 1`` (the printed logistic with the denominator's sign
    corrected and shifted to be odd): it is odd, ``sat(0) = 0``, tends to ``+-1`` at ``+-iota``
    with all derivatives vanishing there, so it joins ``sign`` smoothly. Slope at 0:
    ``k / (2 iota^2)``.
    """
    ax = abs(x)
    if ax >= iota:
        return sign(x)
    return math.tanh(k * x / (2.0 * (iota * iota - ax * ax)))


SWITCH_SIGN = 0
SWITCH_BOUNDARY_LAYER = 1
SWITCH_TANH = 2
SWITCHING_CODES = {"sign": SWITCH_SIGN, "boundary_layer": SWITCH_BOUNDARY_LAYER, "tanh": SWITCH_TANH}
"""Switching functions for the ``sign(s)`` of (3.29) and (3.42) (deviation D2)."""


@kernel(inline=False)
def switch(x: float, code: int, width: float) -> float:
    """Switching function replacing ``sign`` in (3.29) / (3.42).

    ``code`` selects: ``SWITCH_SIGN`` (the literal ``sign``), ``SWITCH_BOUNDARY_LAYER``
    (``clip(x / width, -1, 1)``, the linear boundary layer) or ``SWITCH_TANH``
    (``tanh(x / width)``). ``width`` is ignored by ``sign``.
    """
    if code == SWITCH_SIGN:
        return sign(x)
    if code == SWITCH_BOUNDARY_LAYER:
        y = x / width
        return 1.0 if y > 1.0 else (-1.0 if y < -1.0 else y)
    return math.tanh(x / width)


@kernel(inline=False)
def sig(x: float, p: float) -> float:
    """``sig(x)^p = |x|^p sign(x)``."""
    return sign(x) * abs(x) ** p


@kernel(inline=False)
def wrap_angle(x: float) -> float:
    """Wrap an angle to ``(-pi, pi]``."""
    y = (x + math.pi) % (2.0 * math.pi)  # in [0, 2 pi)
    if y == 0.0:
        y = 2.0 * math.pi
    return y - math.pi
