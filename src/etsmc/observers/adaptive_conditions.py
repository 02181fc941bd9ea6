"""The rows of ``etsmc check`` for the adaptive observer (3.6): Theorems 1 and 2, and its
sampled (forward-Euler) step; and the estimation bounds it contributes to the controller's and
the trigger's rows (:mod:`etsmc.conditions`).

Functions of the observer record ``obs`` and the check context ``ctx``
(:class:`etsmc.conditions.CheckContext`); :class:`etsmc.observers.adaptive.AdaptiveObserver`'s
methods call them (this module imports :mod:`etsmc.theory`, which imports the observer).
"""

from __future__ import annotations

import math

import numpy as np

from etsmc.conditions import CheckContext, Estimation, Row, fmt, pairs
from etsmc.functions import alpha_coefficients
from etsmc.theory import (
    GAMMA_PROOF,
    GAMMA_READINGS,
    adaptive_chi,
    estimation_rate_bound,
    observer_error_bound,
    observer_settling_time,
    pi_max,
    sat_slope_factor,
)


def adaptive_level(obs, delta_bar) -> np.ndarray:
    """``r_bar_i = Delta_bar_i / mu_3i + epsilon_i`` (at least ``r_0i + rho_0i``), shape (2,):
    the level the adaptive gain (3.23) tends to with ``u_eq = Delta`` (Theorem 2)."""
    r0 = np.asarray(obs.r0) + np.asarray(obs.rho0)
    return np.maximum(np.asarray(delta_bar) / np.asarray(obs.mu3) + np.asarray(obs.epsilon), r0)


def _q(obs, delta_bar, r_bar) -> np.ndarray:
    """``Q_i = Delta_bar_i + kappa_2i + r_bar_i`` of Theorem 1, shape (2,)."""
    return delta_bar + np.asarray(obs.kappa2) + r_bar


def estimation(obs, ctx: CheckContext) -> Estimation:
    """Theorem 1's bounds ``(Gamma, gamma)`` of (3.20)-(3.21) under each reading of ``Gamma_i``
    (:data:`etsmc.theory.GAMMA_READINGS`, the proof's (3.20) first), and ``r_bar``."""
    surf = ctx.scenario.surface
    r_bar = obs.adaptive_level(ctx.delta_bar)  # the level it declares (one definition)
    q = _q(obs, ctx.delta_bar, r_bar)
    res = {}
    for reading in GAMMA_READINGS:  # the proof's (3.20) first: the default
        big = estimation_rate_bound(surf, obs, q if reading == GAMMA_PROOF else None)
        res[reading] = (big, observer_error_bound(surf, obs, ctx.b_bar, q if reading ==
                                                  GAMMA_PROOF else None))
    return Estimation(res, r_bar)


def conditions(obs, ctx: CheckContext) -> list[Row]:
    """Theorem 1 (``kappa_1``, (3.8)'s ``T_obs``, the residual set (3.20)-(3.21)) and Theorem
    2's premise (3.26); ``ctx.estimation`` is this observer's own (:func:`estimation`)."""
    surf = ctx.scenario.surface
    a1, _, a3, _, _ = alpha_coefficients(surf.xi, surf.alpha3)
    r_bar = ctx.estimation.level
    q = _q(obs, ctx.delta_bar, r_bar)
    need = np.maximum(q / a1, q / a3)
    ok = bool(np.all(np.asarray(obs.kappa1) > need))
    rows = [Row("theorem1.kappa1", "Theorem 1: observer gain", "Theorem 1",
                f"kappa_1i > max(Q_i / alpha_1, Q_i / alpha_3) = ({fmt(need[0])}, "
                f"{fmt(need[1])})", f"kappa_1 = ({obs.kappa1[0]:g}, {obs.kappa1[1]:g})", ok,
                "a sufficient condition: Theorem 1's convergence guarantee and T_obs do not "
                "apply (the observer may still converge)",
                {"required": need, "actual": list(obs.kappa1), "Q": q, "r_bar": r_bar})]
    sigma0 = np.zeros(2) if obs.s_hat0 == "measured" else ctx.s0
    t_obs = observer_settling_time(obs, surf, q, sigma0, sigma0)
    rows.append(Row("theorem1.T_obs", "Theorem 1: observer settling time", "(3.8)",
                    "T_obs defined (Theorem 1's condition holds)",
                    f"T_obs <= {fmt(t_obs)} s" if math.isfinite(t_obs) else
                    "undefined (kappa_1 condition fails)", None, values={"T_obs": t_obs}))
    res = ctx.estimation.by_reading
    gamma_by = {k: v[1] for k, v in res.items()}
    big_by = {k: v[0] for k, v in res.items()}
    rows.append(Row("theorem1.gamma", "Theorem 1: residual set of the estimation error",
                    "Theorem 1, (3.20)-(3.21)", "-",
                    f"gamma = {pairs(gamma_by)}, Gamma = {pairs(big_by)}, b_bar = "
                    f"{fmt(ctx.b_bar)}", None,
                    values={"gamma": res[GAMMA_PROOF][1], "Gamma": res[GAMMA_PROOF][0],
                            "b_bar": ctx.b_bar, "reading": GAMMA_PROOF,
                            "by_reading": {k: {"Gamma": v[0], "gamma": v[1]}
                                           for k, v in res.items()}}))
    chi = adaptive_chi(surf, obs, ctx.d_dot_bar)
    eps = np.asarray(obs.epsilon)
    rows.append(Row("theorem2.chi", "Theorem 2: the adaptive gain settles within epsilon_i / 2",
                    "(3.26)", f"epsilon_i > 2 chi_i = ({fmt(2 * chi[0])}, {fmt(2 * chi[1])}), "
                    "f(chi_i) = delta_2i / (mu_2i mu_3i)",
                    f"epsilon = ({eps[0]:g}, {eps[1]:g})", bool(np.all(eps > 2.0 * chi)),
                    "Theorem 2's premise: r_i > |Delta_i| (3.27) is not established, nor "
                    "Theorem 1's r_i > Delta_bar_i; raise epsilon_i, mu_2i or mu_3i",
                    {"required": 2.0 * chi, "actual": eps, "chi": chi}))
    return rows


def loop_conditions(obs, ctx: CheckContext) -> list[Row]:
    """The forward-Euler step of (3.6)-(3.7) at the scenario's ``dt`` (found by this project,
    not in the article), with the adaptive gain at its level ``r_bar``."""
    dt, r_bar = ctx.dt, ctx.estimation.level
    # the forward-Euler maps of sigma and e (3.6)-(3.7) contract where their largest slopes
    # times the step stay below 2: sat's largest slope is not its slope at 0
    slope0 = obs.sat_k / (2.0 * obs.sat_iota**2)
    slope = slope0 * sat_slope_factor(obs.sat_k, obs.sat_iota)
    lhs = dt * (np.asarray(obs.kappa2) + r_bar) * slope
    lhs_e = dt * np.asarray(obs.kappa1) * pi_max(ctx.scenario.surface)
    return [Row("discrete.observer_euler", "Forward-Euler observer step is stable",
                "sampled (3.6)", "dt (kappa_2i + r_i) max sat' < 2 and "
                "dt kappa_1i max Psi' < 2",
                f"({lhs[0]:.3g}, {lhs[1]:.3g}) with r_i = r_bar_i = ({fmt(r_bar[0])}, "
                f"{fmt(r_bar[1])}), max sat' = {slope:.4g} ({slope / slope0:.3g} x "
                f"k / (2 iota^2)); ({lhs_e[0]:.3g}, {lhs_e[1]:.3g})",
                bool(np.all(lhs < 2.0) and np.all(lhs_e < 2.0)),
                "the sampled observer may oscillate or diverge; reduce dt, the slope of "
                "sat (k, iota), kappa_2 or kappa_1",
                {"actual": lhs, "actual_e": lhs_e, "sat_slope_max": slope,
                 "sat_slope_0": slope0})]
