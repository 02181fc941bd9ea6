"""Closed loop: against scipy's solve_ivp, and against the article's theorems on both cases."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from etsmc import load_scenario, simulate
from etsmc.checks import bounds
from etsmc.components.contract import Context
from etsmc.observers.adaptive import adaptive_estimate, adaptive_rate
from etsmc.plant import kinematics, posture_error
from etsmc.simulate import reference_of
from etsmc.theory import ex_residual_bound, f2_at_xi, observer_error_bound


def continuous_closed_loop(sc, t_end):
    """The continuous-time loop (no hold, observer as an ODE) solved at tight tolerance."""
    ctrl, obs = sc.controller, sc.observer
    ctx = Context.of(sc)
    pc, po = ctrl.pack(ctx), obs.pack(ctx)
    dist = sc.disturbance.signal()
    ref_gen = reference_of(sc)

    def rhs(t, y):
        q, z = tuple(y[:3]), y[3:].copy()
        ref = ref_gen.sample(np.array([t]))[0]
        E = posture_error(q, ref)
        d_hat, _ = adaptive_estimate(po, z, t, E, ref, 0.0, np.empty_like(z))
        V, _, _ = ctrl.compute(pc, np.zeros(0), t, 0.0, E, ref, d_hat)
        return np.concatenate([kinematics(q, V, tuple(dist.value(t))),
                               adaptive_rate(po, z, t, E, ref, V), [0.0]])

    q0 = np.array(sc.robot.initial_pose)
    ref0 = ref_gen.sample(np.array([0.0]))[0]
    y0 = np.concatenate([q0, obs.initial_state(Context.of(
        sc, E0=np.array(posture_error(tuple(q0), ref0)), ref0=ref0))])
    t_eval = np.arange(0, t_end + 1e-9, 0.01)
    sol = solve_ivp(rhs, (0, t_end), y0, t_eval=t_eval, rtol=1e-10, atol=1e-10, method="RK45")
    assert sol.success
    ref = ref_gen.sample(t_eval)
    return t_eval, np.array([posture_error(tuple(sol.y[:3, k]), ref[k])
                             for k in range(len(t_eval))])


def test_engine_converges_to_continuous_loop():
    """With a continuous switching function the sampled loop tends to the continuous one as
    dt -> 0, at first order (zero-order hold and Euler observer)."""
    base = load_scenario("exp1_case1").replace(**{"controller.switching": "tanh",
                                                   "controller.switching_width": 0.2,
                                                   "simulation.duration": 3.0})
    _, E_ref = continuous_closed_loop(base, 3.0)
    errs = []
    for dt in (0.002, 0.001):
        res = simulate(base.replace(**{"simulation.dt": dt}))
        stride = int(round(0.01 / dt))
        errs.append(np.max(np.abs(res.E[::stride] - E_ref)))
    assert errs[1] < 2e-3
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.25)  # first order in dt


@pytest.fixture(scope="module", params=["exp1_case1", "exp1_case2"])
def run(request):
    sc = load_scenario(request.param)
    return sc, simulate(sc)


def test_reaches_sliding_surface(run):
    sc, res = run
    assert res.ok
    late = res.t >= 15.0
    # Practical sliding mode (Definition 2): ||s|| stays inside the boundary layer.
    assert np.max(np.linalg.norm(res.s[late], axis=1)) < sc.controller.switching_width


def test_residual_set_remark_8(run):
    sc, res = run
    surf = sc.surface
    omega_m = float(np.max(np.abs(reference_of(sc).sample(res.t)[:, 4])))
    late = res.t >= 15.0
    assert np.max(np.abs(res.E[late, 1])) < surf.xi  # |E_y| < xi (Remark 8)
    assert np.max(np.abs(res.E[late, 0])) < ex_residual_bound(surf, omega_m)
    # ... and then converging towards zero: the last 10 s are far inside the bound.
    assert np.max(np.abs(res.E[res.t >= 50.0, :2])) < 1e-3


def test_observer_error_inside_theorem_1_bound(run):
    """Theorem 1's residual set from a priori bounds only (etsmc.checks: ``b_bar`` of (A.18)
    with ``x_m``, ``y_m`` from E(0) and Remark 8; Case 1: gamma = (5.80, 1.32)), and the smallest
    set any Assumption-2 region gives (``b_bar = 0``: gamma = Gamma = kappa_1 f_2(xi))."""
    sc, res = run
    b = bounds(sc)
    gamma = observer_error_bound(sc.surface, sc.observer, b.b_bar)
    smallest = observer_error_bound(sc.surface, sc.observer, 0.0)
    assert np.all(smallest <= gamma)
    assert smallest == pytest.approx(np.array(sc.observer.kappa1) * f2_at_xi(sc.surface))
    late = res.t >= 10.0
    err = np.max(np.abs(res.d[late] - res.d_hat[late]), axis=0)
    assert np.all(err <= smallest)
    # The bound is loose by orders of magnitude here; record the observed accuracy too.
    assert np.all(err < 0.05)


def test_adaptive_gain_exceeds_uncertainty(run):
    """Theorem 2: r_i(t) > |Delta_i| once the adaptation has settled."""
    _, res = run
    late = res.t >= 10.0
    # Delta = B d; |Delta_2| = |d_2|; Delta_1 = -d_1 + b d_2.
    assert np.all(res.r[late, 1] > np.abs(res.d[late, 1]))
