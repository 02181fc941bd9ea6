"""The article's adaptive sliding-mode disturbance observer, Eqs. (3.6), (3.22), (3.23).

State ``z`` (shape ``(9,)``)::

    z = [s_hat_1, s_hat_2, I_1, I_2, u_eq_1, u_eq_2, rho_1, rho_2, b]

with ``I = int_0^t kappa_1 phi_1 dtau`` the integral inside ``sigma`` of (3.6), ``u_eq`` the
filtered equivalent control of (3.22), ``rho`` the adaptive part of ``r = r_0 + rho`` (3.23) and
``b`` (3.4) at the last estimate, kept for the input term of the step (observer contract).

Initial conditions (not given by the article, article notes, item 9, deviation D5): by default
``s_hat(0) = s(0)`` (so ``e(0) = 0``; ``s_hat0 = "zero"`` starts from ``e(0) = s(0)`` instead),
``I(0) = 0``, hence ``sigma(0) = e(0)``; ``u_eq(0)`` and ``rho(0)`` are parameters, zero by
default, so ``r(0) = r_0``.

Discretisation: the observer is a digital filter running on the robot side at the control step;
its ODEs are advanced by forward Euler with the measurement and held command of the step.

The heading component ``e_2 = s_2 - s_hat_2`` is an angle difference and is wrapped to
``(-pi, pi]`` so that a wrap of ``E_theta`` does not look like a jump of ``2 pi`` (deviation D4).
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import Context, layout
from etsmc.conditions import CheckContext, Estimation, Row
from etsmc.functions import psi, sat, wrap_angle
from etsmc.params import STRICT, NonNegative, Pair, Positive
from etsmc.reference import REF
from etsmc.surface import (
    SURFACE,
    apply_b,
    apply_b_inverse,
    coefficients,
    sliding_variable,
    surface_terms,
)

UnitPair = tuple[Annotated[float, Field(gt=0.0, lt=1.0)], Annotated[float, Field(gt=0.0, lt=1.0)]]
L = layout("Adaptive", SURFACE, "kappa1_1", "kappa1_2", "kappa2_1", "kappa2_2", "mu1_1", "mu1_2",
           "r0_1", "r0_2", "mu2_1", "mu2_2", "mu3_1", "mu3_2", "epsilon_1", "epsilon_2", "sat_k",
           "sat_iota")
"""Packed parameters: the surface first (:data:`etsmc.surface.SURFACE`), then the gains of (3.6),
(3.22), (3.23) per channel and ``sat``'s ``k`` and ``iota``."""
Z = layout("AdaptiveState", "s_hat_1", "s_hat_2", "I_1", "I_2", "u_eq_1", "u_eq_2", "rho_1",
           "rho_2", "b")
"""The memory (module docstring)."""


@kernel
def _observer_terms(p: np.ndarray, z: np.ndarray, E, ref: np.ndarray):
    """Shared terms of (3.6): ``(phi_1, phi_2, r, Delta_hat, b, g)``, pairs but ``b``; ``g`` is
    ``J H + P`` of (3.3)."""
    c = coefficients(p)  # the surface heads p
    sat_k, sat_iota = p[L.sat_k], p[L.sat_iota]
    s1, s2, b, g1, g2 = surface_terms(E, ref, p)
    e1 = s1 - z[Z.s_hat_1]
    e2 = wrap_angle(s2 - z[Z.s_hat_2])
    sg1, sg2 = e1 + z[Z.I_1], e2 + z[Z.I_2]  # (3.6): sigma = e + int kappa_1 phi_1
    r1, r2 = p[L.r0_1] + z[Z.rho_1], p[L.r0_2] + z[Z.rho_2]  # (3.23): r = r_0 + rho
    f11, f12 = psi(e1, c), psi(e2, c)  # phi_1 = Psi(e)
    f21, f22 = sat(sg1, sat_k, sat_iota), sat(sg2, sat_k, sat_iota)  # phi_2 = phi_3 = sat(sigma)
    # (3.6): kappa_1 phi_1 + kappa_2 phi_2 + r phi_3
    dh1 = p[L.kappa1_1] * f11 + p[L.kappa2_1] * f21 + r1 * f21
    dh2 = p[L.kappa1_2] * f12 + p[L.kappa2_2] * f22 + r2 * f22
    return (f11, f12), (f21, f22), (r1, r2), (dh1, dh2), b, (g1, g2)


@kernel
def _rates_without_input(p: np.ndarray, z: np.ndarray, terms, c: np.ndarray):
    """Rates of ``(s_hat, I, u_eq, rho)`` of (3.6), (3.22), (3.23), less the ``B(E) V`` term."""
    phi1, phi2, r, delta_hat, _, g = terms
    s_hat = (g[0] + delta_hat[0], g[1] + delta_hat[1])  # (3.6), first line, without B(E) V
    integ = (p[L.kappa1_1] * phi1[0], p[L.kappa1_2] * phi1[1])  # d/dt int kappa_1 phi_1
    # (3.22): u_eq' = mu_1 Psi(-kappa_2 phi_2 - r phi_3 - u_eq)
    ueq = (p[L.mu1_1] * psi(-p[L.kappa2_1] * phi2[0] - r[0] * phi2[0] - z[Z.u_eq_1], c),
           p[L.mu1_2] * psi(-p[L.kappa2_2] * phi2[1] - r[1] * phi2[1] - z[Z.u_eq_2], c))
    # (3.23): rho' = -mu_2 Psi(zeta), zeta = r - |u_eq| / mu_3 - epsilon
    rho = (-p[L.mu2_1] * psi(r[0] - abs(z[Z.u_eq_1]) / p[L.mu3_1] - p[L.epsilon_1], c),
           -p[L.mu2_2] * psi(r[1] - abs(z[Z.u_eq_2]) / p[L.mu3_2] - p[L.epsilon_2], c))
    return s_hat, integ, ueq, rho


@kernel
def adaptive_rate(p: np.ndarray, z: np.ndarray, t: float, E, ref: np.ndarray, V) -> np.ndarray:
    """Time derivative of the observer's state ``z[:8]`` (the continuous-time observer)."""
    terms = _observer_terms(p, z, E, ref)
    s_hat, integ, ueq, rho = _rates_without_input(p, z, terms, coefficients(p))
    bv = apply_b(V, terms[4])
    out = np.empty(8)  # the rates of z[:8], in the layout Z
    for i, (ks, ki, ku, kr) in enumerate(((Z.s_hat_1, Z.I_1, Z.u_eq_1, Z.rho_1),
                                          (Z.s_hat_2, Z.I_2, Z.u_eq_2, Z.rho_2))):
        out[ks], out[ki], out[ku], out[kr] = s_hat[i] + bv[i], integ[i], ueq[i], rho[i]
    return out


@kernel
def adaptive_estimate(p: np.ndarray, z: np.ndarray, t: float, E, ref: np.ndarray, dt: float,
                      out: np.ndarray):
    """Estimate ``d_hat = B^-1(E) Delta_hat`` (3.6) and gains ``r`` (3.23) at ``t``; write to
    ``out`` the forward-Euler step of (3.6), (3.22), (3.23) without its ``B(E) V`` term
    (``b`` in ``out[8]``)."""
    terms = _observer_terms(p, z, E, ref)
    s_hat, integ, ueq, rho = _rates_without_input(p, z, terms, coefficients(p))
    for i, (ks, ki, ku, kr) in enumerate(((Z.s_hat_1, Z.I_1, Z.u_eq_1, Z.rho_1),
                                          (Z.s_hat_2, Z.I_2, Z.u_eq_2, Z.rho_2))):
        out[ks] = z[ks] + dt * s_hat[i]
        out[ki] = z[ki] + dt * integ[i]
        out[ku] = z[ku] + dt * ueq[i]
        out[kr] = z[kr] + dt * rho[i]
    out[Z.b] = terms[4]
    return apply_b_inverse(terms[3], terms[4]), terms[2]


@kernel
def adaptive_commit(p: np.ndarray, z_next: np.ndarray, V, dt: float) -> np.ndarray:
    """Complete the prepared step ``z_next`` with the input term ``dt B(E) V`` of (3.6)."""
    bv = apply_b(V, z_next[Z.b])
    z_next[Z.s_hat_1] += dt * bv[0]
    z_next[Z.s_hat_2] += dt * bv[1]
    return z_next


@register
@dataclass(frozen=True, config=STRICT)
class AdaptiveObserver:
    """Adaptive sliding-mode disturbance observer; defaults from Table 1 (DO, adaptive mechanism).

    ``sat_k`` and ``sat_iota`` are not given in the article (article notes, item 6); the defaults
    give a slope ``k / (2 iota^2) = 5`` at the origin. The forward-Euler stability limit is
    ``dt (kappa_2 + r) k / (2 iota^2) < 2``; with the largest ``r_i`` reached in Experiment 1 at
    ``dt = 0.01`` s (``max_t r_i(t)`` of the shipped runs: 3.93 / 4.44 in Case 1, 5.10 / 6.10 in
    Case 2) the margin ``2 / (dt (kappa_2 + r) k / (2 iota^2))`` is 6.7x / 6.2x in Case 1 and
    5.6x / 4.9x in Case 2: at least 4.9x (see ``docs/reproduction.md``, deviation D3).
    """

    kind: Literal["adaptive"] = "adaptive"
    kappa1: Pair = (2.0, 2.0)
    """Gains ``kappa_1i`` of (3.6), 1/s."""
    kappa2: Pair = (2.0, 2.0)
    """Gains ``kappa_2i`` of (3.6)."""
    mu1: Pair = (10.0, 10.0)
    """Filter gains ``mu_1i`` of (3.22), 1/s."""
    r0: Pair = (0.1, 0.1)
    """Offsets ``r_0i`` of (3.23)."""
    mu2: Pair = (10.0, 10.0)
    """Adaptation gains ``mu_2i`` of (3.23), 1/s."""
    mu3: UnitPair = (0.1, 0.1)
    """Scaling factors ``mu_3i`` of (3.23), ``0 < mu_3i < 1``."""
    epsilon: Pair = (0.1, 0.1)
    """Safety margins ``epsilon_i`` of (3.23)."""
    sat_k: Positive = 0.1
    """``k`` of ``sat`` (not in the article)."""
    sat_iota: Positive = 0.1
    """``iota`` of ``sat`` (not in the article), the boundary where ``sat`` meets ``sign``."""
    u_eq0: tuple[float, float] = (0.0, 0.0)
    """Initial filter state ``u_eq(0)`` (not in the article)."""
    rho0: tuple[NonNegative, NonNegative] = (0.0, 0.0)
    """Initial adaptive state ``rho(0)`` (not in the article); ``r(0) = r_0 + rho(0)``."""
    s_hat0: Literal["measured", "zero"] = "measured"
    """Initial estimate ``s_hat(0)`` (not in the article): the measured ``s(0)`` (``e(0) = 0``) or
    zero (``e(0) = s(0)``)."""

    name: ClassVar[str] = "adaptive"
    role: ClassVar[str] = "observer"
    layout: ClassVar = L

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`."""
        return np.concatenate([ctx.surface.pack(), self.kappa1, self.kappa2, self.mu1, self.r0,
                               self.mu2, self.mu3, self.epsilon, [self.sat_k, self.sat_iota]])

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`Z`: ``s_hat(0)`` from the measured error (deviation D5), the rest from
        the record."""
        s0 = sliding_variable(tuple(ctx.E0), ctx.ref0[REF.omega_r], ctx.surface.pack())
        if self.s_hat0 == "zero":
            s0 = (0.0, 0.0)
        return np.array([*s0, 0.0, 0.0, *self.u_eq0, *self.rho0, 0.0], dtype=np.float64)

    def adaptive_level(self, delta_bar) -> np.ndarray:
        """The level ``r_bar`` (shape (2,)) its adaptive gain (3.23) tends to for a bound
        ``delta_bar`` (shape (2,)) of ``Delta = B d`` (Theorem 2): the capability the run's
        judge reads (:func:`etsmc.observers.adaptive_conditions.adaptive_level`)."""
        from etsmc.observers import adaptive_conditions

        return adaptive_conditions.adaptive_level(self, delta_bar)

    def estimation(self, ctx: CheckContext) -> Estimation:
        """Theorem 1's estimation bounds, for the controller's and the trigger's rows
        (:func:`etsmc.observers.adaptive_conditions.estimation`)."""
        from etsmc.observers import adaptive_conditions

        return adaptive_conditions.estimation(self, ctx)

    def conditions(self, ctx: CheckContext) -> list[Row]:
        """Theorems 1 and 2 (:func:`etsmc.observers.adaptive_conditions.conditions`)."""
        from etsmc.observers import adaptive_conditions

        return adaptive_conditions.conditions(self, ctx)

    def loop_conditions(self, ctx: CheckContext) -> list[Row]:
        """Its forward-Euler step (:func:`etsmc.observers.adaptive_conditions.loop_conditions`)."""
        from etsmc.observers import adaptive_conditions

        return adaptive_conditions.loop_conditions(self, ctx)

    estimate = staticmethod(adaptive_estimate)
    commit = staticmethod(adaptive_commit)
