"""The article's adaptive sliding-mode disturbance observer, Eqs. (3.6), (3.22), (3.23).

State ``z`` (shape ``(8,)``)::

    z = [s_hat_1, s_hat_2, I_1, I_2, u_eq_1, u_eq_2, rho_1, rho_2]

with ``I = int_0^t kappa_1 phi_1 dtau`` the integral inside ``sigma`` of (3.6), ``u_eq`` the
filtered equivalent control of (3.22) and ``rho`` the adaptive part of ``r = r_0 + rho`` (3.23).

Initial conditions (not given by the article, NOTES item 9, deviation D5): by default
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
from etsmc.functions import psi, sat, wrap_angle
from etsmc.params import STRICT, NonNegative, Pair, Positive
from etsmc.surface import SurfaceParams, apply_b, apply_b_inverse, coefficient_b, drift, sliding_variable

UnitPair = tuple[Annotated[float, Field(gt=0.0, lt=1.0)], Annotated[float, Field(gt=0.0, lt=1.0)]]
NP = 7  # length of the packed surface array at the head of p


@kernel
def _observer_terms(p: np.ndarray, z: np.ndarray, E: np.ndarray, ref: np.ndarray):
    """Shared terms of (3.6): ``(e, phi_1, phi_2, r, Delta_hat, b)``."""
    sp = p[:NP]
    k1, k2 = p[NP:NP + 2], p[NP + 2:NP + 4]
    r0 = p[NP + 6:NP + 8]
    sat_k, sat_iota = p[NP + 14], p[NP + 15]
    s = sliding_variable(E, ref[4], sp)
    e = np.empty(2)
    e[0] = s[0] - z[0]
    e[1] = wrap_angle(s[1] - z[1])
    sigma = e + z[2:4]  # (3.6): sigma = e + int kappa_1 phi_1
    r = r0 + z[6:8]  # (3.23): r = r_0 + rho
    phi1 = np.empty(2)
    phi2 = np.empty(2)
    for i in range(2):
        phi1[i] = psi(e[i], sp[1:])
        phi2[i] = sat(sigma[i], sat_k, sat_iota)  # phi_2 = phi_3 = sat(sigma)
    delta_hat = k1 * phi1 + k2 * phi2 + r * phi2  # (3.6)
    b = coefficient_b(E, ref[4], sp)
    return e, phi1, phi2, r, delta_hat, b


@kernel
def adaptive_estimate(p: np.ndarray, z: np.ndarray, t: float, E: np.ndarray,
                      ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Disturbance estimate ``d_hat = B^-1(E) Delta_hat``, Eq. (3.6), and gains ``r(t)`` (3.23)."""
    _, _, _, r, delta_hat, b = _observer_terms(p, z, E, ref)
    return apply_b_inverse(delta_hat, b), r


@kernel
def adaptive_rate(p: np.ndarray, z: np.ndarray, t: float, E: np.ndarray, ref: np.ndarray,
                  V: np.ndarray) -> np.ndarray:
    """Time derivative of the state: (3.6), the filter (3.22) and the adaptive law (3.23)."""
    sp = p[:NP]
    k1, k2 = p[NP:NP + 2], p[NP + 2:NP + 4]
    mu1, mu2, mu3, eps = p[NP + 4:NP + 6], p[NP + 8:NP + 10], p[NP + 10:NP + 12], p[NP + 12:NP + 14]
    e, phi1, phi2, r, delta_hat, b = _observer_terms(p, z, E, ref)
    s_hat_rate = drift(E, ref, sp) + apply_b(V, b) + delta_hat  # (3.6), first line
    rate = np.empty(8)
    rate[0:2] = s_hat_rate
    rate[2:4] = k1 * phi1  # d/dt int kappa_1 phi_1
    for i in range(2):
        u_eq = z[4 + i]
        rate[4 + i] = mu1[i] * psi(-k2[i] * phi2[i] - r[i] * phi2[i] - u_eq, sp[1:])  # (3.22)
        zeta = r[i] - abs(u_eq) / mu3[i] - eps[i]  # (3.23)
        rate[6 + i] = -mu2[i] * psi(zeta, sp[1:])  # (3.23)
    return rate


@kernel
def adaptive_advance(p: np.ndarray, z: np.ndarray, t: float, E: np.ndarray, ref: np.ndarray,
                     V: np.ndarray, dt: float) -> np.ndarray:
    """One forward-Euler step of :func:`adaptive_rate`."""
    return z + dt * adaptive_rate(p, z, t, E, ref, V)


@dataclass(frozen=True, config=STRICT)
class AdaptiveObserver:
    """Adaptive sliding-mode disturbance observer; defaults from Table 1 (DO, adaptive mechanism).

    ``sat_k`` and ``sat_iota`` are not given in the article (NOTES item 6); the defaults give a
    slope ``k / (2 iota^2) = 5`` at the origin, a margin of about 8x below the forward-Euler
    stability limit ``dt (kappa_2 + r) k / (2 iota^2) < 2`` at ``dt = 0.01`` s for the gains
    ``r`` reached in Experiment 1 (see ``docs/reproduction.md``, deviation D3).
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

    def pack(self, surface: SurfaceParams) -> np.ndarray:
        """``[surface(7), kappa1, kappa2, mu1, r0, mu2, mu3, epsilon, sat_k, sat_iota]`` (23,)."""
        return np.concatenate([surface.pack(), self.kappa1, self.kappa2, self.mu1, self.r0,
                               self.mu2, self.mu3, self.epsilon, [self.sat_k, self.sat_iota]])

    def initial_state(self, surface: SurfaceParams, E0: np.ndarray, ref0: np.ndarray) -> np.ndarray:
        s0 = sliding_variable(E0, ref0[4], surface.pack())
        if self.s_hat0 == "zero":
            s0 = np.zeros(2)
        return np.concatenate([s0, [0.0, 0.0], self.u_eq0, self.rho0])

    estimate = staticmethod(adaptive_estimate)
    advance = staticmethod(adaptive_advance)
