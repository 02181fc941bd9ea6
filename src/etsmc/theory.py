"""The article's bounds, computed from parameters so they can be set beside a simulation.

Theorem 1 (observer residual set and settling time (3.8)), Theorem 3 (controller settling time
(3.30)) and Remark 8 (residual set of ``E_x``). Bounds of Assumptions 1-3 (``v_m``, ``omega_m``,
``g``, ``x_m``, ``y_m``, ``delta_1i``) are arguments: the article gives no values for them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etsmc.functions import alpha_coefficients, f, psi_coefficients
from etsmc.observers.adaptive import AdaptiveObserver
from etsmc.surface import SurfaceParams


def f2_at_xi(surface: SurfaceParams) -> float:
    """``alpha_2 xi + alpha_1 sin^2(xi) + alpha_2 = f_2(xi)``, the factor of (3.20) and Remark 8."""
    return f(surface.xi, psi_coefficients(surface.xi, surface.alpha3))


def b_bound(surface: SurfaceParams, omega_m: float, x_m: float, y_m: float) -> float:
    """``b_bar = y_m + 2 lambda omega_m alpha_3 x_m / xi``, Eq. (A.18) (with (A.5))."""
    return y_m + 2.0 * surface.lam * omega_m * surface.alpha3 * x_m / surface.xi


def observer_error_bound(surface: SurfaceParams, obs: AdaptiveObserver, b_bar: float,
                         q: tuple[float, float] | None = None) -> np.ndarray:
    """Residual set ``gamma = [Gamma_1 + b_bar Gamma_2, Gamma_2]`` of Theorem 1, Eq. (3.21).

    With ``q = None`` it uses ``Gamma_i = kappa_1i f_2(xi)`` as printed in Theorem 1's
    statement; with ``q = (Q_1, Q_2)`` it uses (3.20), ``Gamma_i = kappa_1i f_2(xi) + Q_i``,
    which the proof derives (the statement drops ``Q_i``: deviation noted in the docs).
    """
    gam = np.array(obs.kappa1) * f2_at_xi(surface)
    if q is not None:
        gam = gam + np.asarray(q)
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
    """Bound on ``beta_1(E_x_k)`` at the given ``|E_x_k|``."""
    beta2_min: float
    beta3_min: float
    satisfied: dict
    """``{"beta1": bool, "beta2": bool, "beta3": bool}`` for the gains passed in."""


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
    The ``beta_2`` inside the bound of ``beta_1`` is the gain passed in.
    """
    lam, a3, xi = surface.lam, surface.alpha3, surface.xi
    L = 2.0 * lam * omega_m * a3 / xi**2
    m = 2.0 * lam * omega_m * a3 / xi
    beta2_min = 2.0 * k_s + delta + gamma2
    beta3_min = 2.0 * k_s + gamma1 + (y_m + m * x_m) * gamma2
    braces = (v_m * (1.0 + 2.0 * math.sqrt(1.0 + L * L))
              + (omega_m + k_s + beta2) * (xi**2 / (2.0 * lam * omega_m * a3)
                                           + m * (1.0 + abs(ex_k) / xi))
              + xi * omega_dot_m / omega_m + gamma1 + y_m + m * x_m)
    beta1_min = braces * delta + beta3
    return ETGainBounds(beta1_min, beta2_min, beta3_min,
                        {"beta1": beta1 >= beta1_min, "beta2": beta2 >= beta2_min,
                         "beta3": beta3 >= beta3_min})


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
