"""The article's bounds, computed from parameters so they can be set beside a simulation.

Theorem 1 (observer residual set and settling time (3.8)), Theorem 2's premise, Theorem 3
(controller settling time (3.30)), Theorem 4's gains (3.45), Theorem 5's ``Gamma`` (3.51) and
Remark 8 (residual set of ``E_x``), and the slopes that decide whether the sampled observer is
stable. Bounds of Assumptions 1-3 (``v_m``, ``omega_m``, ``g``, ``x_m``, ``y_m``, ``delta_1i``)
are arguments: the article gives no values for them.

Two statements of the article can be read two ways (``docs/checks.md``, deviations D17, D18):

- Theorem 1's ``Gamma_i``: ``kappa_1i f_2(xi)`` in the statement, ``kappa_1i f_2(xi) + Q_i``
  in the proof's (3.20) (:data:`GAMMA_READINGS`; the proof's form is the default, it is the
  only one the proof establishes);
- the ``beta_3`` inside (3.45)'s bound of ``beta_1``: the gain ``beta_3`` itself (reading "A")
  or the bound of (3.45)'s third line (reading "B", the default: what Case 1 of Theorem 4's
  proof uses).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from etsmc._kernel import python_function
from etsmc.functions import alpha_coefficients, f, pi_, psi_coefficients
from etsmc.observers.adaptive import AdaptiveObserver
from etsmc.surface import SurfaceParams

GAMMA_PROOF, GAMMA_STATEMENT = "proof", "statement"
GAMMA_READINGS = (GAMMA_PROOF, GAMMA_STATEMENT)
"""Readings of Theorem 1's ``Gamma_i``, the default first: (3.20) ``kappa_1i f_2(xi) + Q_i``
(what the proof derives) and the statement's ``kappa_1i f_2(xi)``."""
BETA1_BOUND, BETA1_GAIN = "B", "A"
BETA1_READINGS = (BETA1_BOUND, BETA1_GAIN)
"""Readings of the ``beta_3`` in (3.45)'s bound of ``beta_1``, the default first: "B", the
bound ``2 k_s + gamma_1 + b_bar gamma_2`` of (3.45)'s third line (Case 1 of the proof needs
``beta_1 >= {...} delta + 2 k_s + gamma_1 + b_bar gamma_2``, nothing more), and "A", the gain
``beta_3`` itself (with (3.42)'s ``beta_1 = |E_x_k| + beta_3`` no gain meets it near
``E_x_k = 0``)."""


def f2_at_xi(surface: SurfaceParams) -> float:
    """``alpha_2 xi + alpha_1 sin^2(xi) + alpha_2 = f_2(xi)``, the factor of (3.20) and Remark 8."""
    return f(surface.xi, psi_coefficients(surface.xi, surface.alpha3))


def b_bound(surface: SurfaceParams, omega_m: float, x_m: float, y_m: float) -> float:
    """``b_bar = y_m + 2 lambda omega_m alpha_3 x_m / xi``, Eq. (A.18) (with (A.5))."""
    return y_m + 2.0 * surface.lam * omega_m * surface.alpha3 * x_m / surface.xi


def estimation_rate_bound(surface: SurfaceParams, obs: AdaptiveObserver,
                          q: tuple[float, float] | np.ndarray | None = None) -> np.ndarray:
    """``Gamma_i`` of Theorem 1, shape ``(2,)``: ``kappa_1i f_2(xi)`` as printed in the
    statement (``q = None``), or ``kappa_1i f_2(xi) + Q_i`` of (3.20), the bound of
    ``|e_i'| = |Delta_i - Delta_hat_i|`` that the proof derives (``q = (Q_1, Q_2)``)."""
    gam = np.array(obs.kappa1) * f2_at_xi(surface)
    return gam if q is None else gam + np.asarray(q)


def observer_error_bound(surface: SurfaceParams, obs: AdaptiveObserver, b_bar: float,
                         q: tuple[float, float] | None = None) -> np.ndarray:
    """Residual set ``gamma = [Gamma_1 + b_bar Gamma_2, Gamma_2]`` of Theorem 1, Eq. (3.21).

    With ``q = None`` it uses ``Gamma_i = kappa_1i f_2(xi)`` as printed in Theorem 1's
    statement; with ``q = (Q_1, Q_2)`` it uses (3.20), ``Gamma_i = kappa_1i f_2(xi) + Q_i``,
    which the proof derives (:func:`estimation_rate_bound`; deviation D17 in the docs).
    """
    gam = estimation_rate_bound(surface, obs, q)
    return np.array([gam[0] + b_bar * gam[1], gam[1]])


def observer_gain_condition(surface: SurfaceParams, obs: AdaptiveObserver,
                            q: tuple[float, float]) -> np.ndarray:
    """Theorem 1's condition ``kappa_1i > max(Q_i / alpha_1, Q_i / alpha_3)``, per channel."""
    a1, _, a3, _, _ = alpha_coefficients(surface.xi, surface.alpha3)
    return np.array(obs.kappa1) > np.maximum(np.asarray(q) / a1, np.asarray(q) / a3)


def ex_residual_bound(surface: SurfaceParams, omega_m: float) -> float:
    """Remark 8: ``|E_x| < lambda omega_m (alpha_2 xi + alpha_1 sin^2 xi + alpha_2)``."""
    return surface.lam * omega_m * f2_at_xi(surface)


@dataclass(frozen=True)
class ControllerBound:
    """Theorem 3's reaching and sliding times; ``applies`` is False where a condition fails."""

    K1: float
    K2: float
    T_rc: float
    T_rs: float
    applies: bool


def controller_settling(surface: SurfaceParams, beta: tuple[float, float], k: float,
                        gamma: np.ndarray, s0: np.ndarray, Ey0: float, g: float) -> ControllerBound:
    """``T_rc`` (3.33) and ``T_rs`` (3.41) of Theorem 3 (``T_c <= T_obs + T_rc + T_rs``)."""
    a1 = alpha_coefficients(surface.xi, surface.alpha3)[0]
    K1 = math.sqrt(2.0) * min(beta[0] - gamma[0], beta[1] - gamma[1])
    K2 = 2.0 * k
    V3 = 0.5 * float(np.dot(s0, s0))
    applies = K1 > 0.0
    T_rc = 2.0 / K2 * math.log(1.0 + K2 / K1 * math.sqrt(V3)) if applies else math.inf
    V4 = 0.5 * Ey0 * Ey0
    den = surface.lam * g * g  # underflows to 0 for g below about 1e-154: no finite bound
    T_rs = (6.0 * V4 ** (1.0 / 6.0) / 2.0 ** (5.0 / 6.0) + 1.0 / a1) / den if den > 0 else math.inf
    return ControllerBound(K1, K2, T_rc, T_rs, applies)


@dataclass(frozen=True)
class ETGainBounds:
    """Lower bounds of (3.45) and whether given gains meet them."""

    beta1_min: float
    """Bound on ``beta_1(E_x_k)`` at the given ``|E_x_k|``, reading "A" (``{...} delta`` plus
    the gain ``beta_3`` passed in)."""
    beta2_min: float
    beta3_min: float
    satisfied: dict
    """``{"beta1": bool, "beta2": bool, "beta3": bool}`` for the gains passed in (``beta1``:
    reading "A"; reading "B" is ``beta1 >= beta1_min_B``)."""
    beta1_min_B: float = math.nan
    """Bound on ``beta_1(E_x_k)``, reading "B" (``{...} delta`` plus ``beta3_min``)."""


def et_gain_bounds(surface: SurfaceParams, *, v_m: float, omega_m: float, omega_dot_m: float,
                   x_m: float, y_m: float, k_s: float, delta: float, gamma1: float,
                   gamma2: float, ex_k: float, beta1: float, beta2: float,
                   beta3: float) -> ETGainBounds:
    """The gain conditions (3.45) of Theorem 4, evaluated, and the given gains checked.

    ``beta_2 >= 2 k_s + delta + gamma_2``;
    ``beta_3 >= 2 k_s + gamma_1 + (y_m + 2 lambda omega_m alpha_3 x_m / xi) gamma_2``;
    ``beta_1(E_x_k) >= {v_m (1 + 2 sqrt(1 + L^2)) + (omega_m + k_s + beta_2) (xi^2 / (2 lambda omega_m
    alpha_3) + (2 lambda omega_m alpha_3 / xi)(1 + |E_x_k| / xi)) + xi omega_dot_m / omega_m + gamma_1
    + y_m + 2 lambda omega_m alpha_3 x_m / xi} delta + beta_3`` with ``L = 2 lambda omega_m alpha_3 / xi^2``.
    The ``beta_2`` inside the bound of ``beta_1`` is the gain passed in. The final ``beta_3`` is
    read both ways (:data:`BETA1_READINGS`): the gain passed in (``beta1_min``, reading "A") and
    the bound ``beta3_min`` (``beta1_min_B``, reading "B", what Case 1 of the proof needs: with
    ``sign(s) = sign(s_k)``, (3.46) less ``beta_1 |s_1| + beta_2 |s_2|`` is at most
    ``-2 k_s ||s||_1 + k_s ||s||`` when ``beta_1 >= {...} delta + 2 k_s + gamma_1 +
    b_bar gamma_2`` and ``beta_2 >= 2 k_s + delta + gamma_2``).
    """
    lam, a3, xi = surface.lam, surface.alpha3, surface.xi
    L = 2.0 * lam * omega_m * a3 / xi / xi  # infinite, not an error, where xi^2 underflows
    m = 2.0 * lam * omega_m * a3 / xi
    beta2_min = 2.0 * k_s + delta + gamma2
    beta3_min = 2.0 * k_s + gamma1 + (y_m + m * x_m) * gamma2
    braces = (v_m * (1.0 + 2.0 * math.sqrt(1.0 + L * L))
              + (omega_m + k_s + beta2) * (xi**2 / (2.0 * lam * omega_m * a3)
                                           + m * (1.0 + abs(ex_k) / xi))
              + xi * omega_dot_m / omega_m + gamma1 + y_m + m * x_m)
    beta1_min = braces * delta + beta3
    beta1_min_b = braces * delta + beta3_min
    return ETGainBounds(beta1_min, beta2_min, beta3_min,
                        {"beta1": beta1 >= beta1_min, "beta2": beta2 >= beta2_min,
                         "beta3": beta3 >= beta3_min}, beta1_min_b)


def observer_settling_time(obs: AdaptiveObserver, surface: SurfaceParams, q: np.ndarray,
                           sigma0: np.ndarray, e0: np.ndarray) -> float:
    """Observer settling-time bound ``T_obs <= T_or + T_os`` of Theorem 1, Eq. (3.8).

    ``T_or <= sqrt(2) V_0^(1/2)(sigma_0) / lambda_min(kappa_2)`` with ``V_0 = sigma^T sigma / 2``,
    ``T_os = max_i t_3i``, ``t_3i = 6 V_1i^(1/6)(e_i(0)) / ((kappa_1i alpha_3 - Q_i) 2^(5/6))
    + 1 / (kappa_1i alpha_1 - Q_i)`` with ``V_1i = e_i^2 / 2`` and ``Q_i = Delta_bar_i + kappa_2i
    + r_i`` (``q``). ``inf`` where Theorem 1's condition ``kappa_1i > max(Q_i / alpha_1,
    Q_i / alpha_3)`` fails: the bound is then not defined.
    """
    a1, _, a3, _, _ = alpha_coefficients(surface.xi, surface.alpha3)
    k1, k2 = np.asarray(obs.kappa1), np.asarray(obs.kappa2)
    if not np.all((k1 * a1 > q) & (k1 * a3 > q)):
        return math.inf
    v0 = 0.5 * float(np.dot(sigma0, sigma0))
    t_or = math.sqrt(2.0) * math.sqrt(v0) / float(np.min(k2))
    v1 = 0.5 * np.asarray(e0) ** 2
    t3 = 6.0 * v1 ** (1.0 / 6.0) / ((k1 * a3 - q) * 2.0 ** (5.0 / 6.0)) + 1.0 / (k1 * a1 - q)
    return t_or + float(np.max(t3))


def inter_event_gamma(*, v_m: float, omega_m: float, x_m: float, y_m: float, weight: float,
                      v_bar: float, omega_bar: float, d_bar: np.ndarray,
                      d_dot_bar: np.ndarray) -> float:
    """A priori ``Gamma`` of Theorem 5, Eq. (3.51), from the error dynamics (2.4) over the region
    ``Omega_E`` of Assumption 2.

    ``Gamma >= sup(|E_x'| + w |E_y'| + |E_theta'| + |d_hat_1'| + |d_hat_2'|)``, with
    ``|E_x'| <= (omega_bar + d_2) y_m + v_bar + d_1 + v_m``, ``|E_y'| <= (omega_bar + d_2) x_m + v_m``,
    ``|E_theta'| <= omega_m + omega_bar + d_2`` (``d_i`` the bounds ``delta_1i`` of Assumption 3,
    ``v_bar``, ``omega_bar`` bounds on the command over ``Omega_E``) and, as the proof of Theorem 5
    assumes a converged estimate, ``|d_hat_i'| <= delta_2i``. ``w`` is the weight of ``E_y`` in
    (3.43).
    """
    w_tot = omega_bar + d_bar[1]
    ex = w_tot * y_m + v_bar + d_bar[0] + v_m
    ey = w_tot * x_m + v_m
    eth = omega_m + w_tot
    return float(ex + weight * ey + eth + d_dot_bar[0] + d_dot_bar[1])


def pi_max(surface: SurfaceParams, y_m: float = math.inf) -> float:
    """``max |Pi(y)|`` over ``|y| <= y_m``, Eq. (3.5) (the largest slope of ``Psi``).

    ``Pi`` is linear on ``[0, xi)``, ``alpha_1 sin(2 y) + alpha_2`` on ``[xi, 1)`` and decreasing
    on ``[1, inf)``, and continuous: its maximum is at ``0``, ``xi``, ``pi / 4`` (the crest of
    the sine, where it lies in ``[xi, 1)``), ``1`` or ``y_m``. Tighter than (A.5)'s
    ``2 alpha_3 / xi`` (1.99 against 4 for ``xi = 0.5``, ``alpha_3 = 1``).
    """
    c = psi_coefficients(surface.xi, surface.alpha3)
    ends = [0.0, surface.xi, 1.0, math.pi / 4.0]
    pts = [y for y in ends if y <= y_m] + ([y_m] if math.isfinite(y_m) else [])
    pi_py = python_function(pi_)
    return max(abs(pi_py(y, c)) for y in pts)


def command_sup(surface: SurfaceParams, *, beta1: float, beta2: float, k: float, k_s: float,
                lam_s: float, t: float, v_m: float, omega_m: float, omega_dot_m: float,
                x_m: float, y_m: float, d_hat_bar: np.ndarray) -> tuple[float, float]:
    """Upper bounds ``(v_bar, omega_bar)`` of ``|v|``, ``|omega|`` of the proposed law (3.29) /
    (3.42) over Assumption 2's region ``|E_x| <= x_m``, ``|E_y| <= y_m``, ``|E_theta| <= pi``,
    Assumption 1's ``|v_r| <= v_m``, ``|omega_r| <= omega_m``, ``|omega_r'| <= omega_dot_m``,
    the times ``[0, t]`` and ``|d_hat_i| <= d_hat_bar_i`` (a proof, term by term, not a grid).

    With ``V = -B^-1 u - d_hat = (u_1 + b u_2, u_2) - d_hat`` (3.3), ``|sw| <= 1`` for every
    switching function and ``f``, ``Pi`` of (2.6), (3.5) bounded by their values at ``y_m``
    (``f`` increases, :func:`pi_max`):
    ``|s_1| <= S_1 = x_m + lambda omega_m f(y_m)``, ``|s_2| <= S_2 = pi``;
    ``|k_s^2 s_i / (k_s ||s|| + exp(-lambda_s t))| <= k_s^2 S_i / (k_s S_i + exp(-lambda_s t))``,
    largest at the end ``t`` of the run;
    ``|u_1| <= v_m sqrt(1 + (lambda omega_m Pi_max)^2) + lambda omega_dot_m f(y_m) + beta_1
    + k S_1 + theta_1``, ``|u_2| <= omega_m + beta_2 + k S_2 + theta_2``, and
    ``|b| <= y_m + lambda omega_m x_m Pi_max`` (A.1). ``beta_1`` is (3.42)'s largest
    ``|E_x_k| + beta_3 = x_m + beta_3`` for the event-triggered law.
    """
    lam = surface.lam
    c = psi_coefficients(surface.xi, surface.alpha3)
    fy = f(y_m, c)
    pm = pi_max(surface, y_m)
    e = math.exp(-lam_s * t)
    big_s = np.array([x_m + lam * omega_m * fy, math.pi])
    theta = k_s * k_s * big_s / (k_s * big_s + e)
    u1 = (v_m * math.hypot(1.0, lam * omega_m * pm) + lam * omega_dot_m * fy + beta1
          + k * big_s[0] + theta[0])
    u2 = omega_m + beta2 + k * big_s[1] + theta[1]
    b_max = y_m + lam * omega_m * x_m * pm
    return float(u1 + b_max * u2 + d_hat_bar[0]), float(u2 + d_hat_bar[1])


@functools.lru_cache(maxsize=256)
def sat_slope_factor(k: float, iota: float) -> float:
    """``max sat'(x) / sat'(0)`` of the observer's ``sat`` (after (3.6), corrected form D1).

    With ``z = x / iota`` and ``c = k / (2 iota)``, ``sat(x) = tanh(c z / (1 - z^2))`` on
    ``|z| < 1`` and ``sat'(x) = (k / (2 iota^2)) sech^2(c z / (1 - z^2)) (1 + z^2) / (1 - z^2)^2``:
    the factor depends on ``c`` alone, 1 for a steep ``sat`` (large ``c``) and growing as ``c``
    shrinks (4.47 for ``k = iota = 0.1``). Found on a grid of ``z`` and refined around its best
    point by ``scipy.optimize.minimize_scalar``.
    """
    from scipy.optimize import minimize_scalar

    cc = k / (2.0 * iota)

    def ratio(z):
        u = np.minimum(cc * z / (1.0 - z * z), 350.0)  # sech^2 underflows to 0 beyond
        return (1.0 + z * z) / ((1.0 - z * z) ** 2 * np.cosh(u) ** 2)

    grid = np.linspace(0.0, 1.0, 401)[:-1]
    vals = ratio(grid)
    i = int(np.argmax(vals))
    lo, hi = grid[max(i - 1, 0)], (grid[i + 1] if i + 1 < grid.size else 1.0 - 1e-12)
    best = minimize_scalar(lambda z: -float(ratio(np.float64(z))), bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-12})
    return float(max(vals[i], -best.fun))


def f_inverse(y: float, surface: SurfaceParams) -> float:
    """The ``x >= 0`` with ``f(x) = y``, ``f`` of (2.6) (increasing from ``f(0) = 0``), by
    ``scipy.optimize.brentq``."""
    from scipy.optimize import brentq

    if y <= 0.0:
        return 0.0
    c = psi_coefficients(surface.xi, surface.alpha3)
    # f(x) = alpha_3 x^(2/3) from x = 1 on: the root is at most that x; twice it brackets the
    # root strictly (at the x itself, f(x) - y rounds to 0 or either sign)
    hi = 2.0 * max(1.0, (y / surface.alpha3) ** 1.5)
    if not math.isfinite(hi):
        return math.inf
    return float(brentq(lambda x: f(x, c) - y, 0.0, hi, xtol=1e-14, rtol=1e-14))


def adaptive_chi(surface: SurfaceParams, obs: AdaptiveObserver, d_dot_bar: np.ndarray,
                 k_phi: float = 1.0) -> np.ndarray:
    """``chi_i`` of Theorem 2's proof, ``f(chi_i) = k_phi delta_2i / (mu_2i mu_3i)`` (after
    (3.25)): the adaptive law's ``zeta_i`` ends within ``|zeta_i| <= chi_i``, and (3.26) needs
    ``chi_i < epsilon_i / 2``. ``k_phi > 1`` is a safety margin the article does not give; at
    ``k_phi = 1`` ``chi_i`` is smallest, so the premise holds for some ``k_phi > 1`` exactly when
    it holds there. The ``f`` is the surface's (the adaptive law (3.23) uses the same ``Psi``)."""
    y = k_phi * np.asarray(d_dot_bar) / (np.asarray(obs.mu2) * np.asarray(obs.mu3))
    return np.array([f_inverse(float(v), surface) for v in y])
