"""Conformance of every registered controller, observer and trigger with its contract.

Each component's kernels are called with the contract's argument types, checked for shapes,
purity (inputs unchanged but the state each role owns) and determinism; through the compiled
engine's dispatch kernels (:mod:`etsmc.dispatch`, with the component's code) they must return what
the plain Python function returns. Beside the contract, each role is fed designed inputs whose
outcome is derived by hand from the article's equations (written out below, not taken from the
package): a trigger just below and just above its threshold, a controller's command at zero error
and at a designed error, the observer's estimate at a designed state, and the codes of a
combination reaching kernels that the alternatives would not imitate.
"""

import dataclasses
import math

import numpy as np
import pytest

from etsmc import dispatch
from etsmc._kernel import JIT, python_function
from etsmc.actuators import ACTUATORS, IdealActuator
from etsmc.components.contract import Context
from etsmc.config import Scenario
from etsmc.controllers import CONTROLLERS
from etsmc.observers import OBSERVERS
from etsmc.plants import COMPILED_PLANTS, KinematicPlant
from etsmc.sensors import SENSORS, IdealSensor
from etsmc.surface import SurfaceParams
from etsmc.triggers import TRIGGERS

SURF = SurfaceParams()
E = (0.3, -0.2, 0.1)
REF = np.array([0.0, 0.0, 0.0, 0.7, 0.6, 0.0, 0.0])
D_HAT = (0.05, -0.02)
CTX = Context(dt=0.01, n_steps=100, surface=SURF, E0=np.array(E), ref0=REF)
"""The packing context of the designed inputs (the contract's one record)."""


def ctx(**changes) -> Context:
    return dataclasses.replace(CTX, **changes)


def compiled(name: str):
    """The compiled dispatch function ``name`` of the registry's generated loop."""
    from etsmc.components.generate import compiled as loop

    return getattr(loop(), name)


def hand_alpha(xi: float, a3: float) -> tuple[float, float, float, float, float]:
    """``alpha_1 .. alpha_5`` written out from (2.11)."""
    den = 6 * math.sin(2) - 3 * math.sin(1) ** 2
    a1, a2 = a3 / den, (3 * math.sin(2) - 2 * math.sin(1) ** 2) / den * a3
    s2, sx = math.sin(xi) ** 2, xi * math.sin(2 * xi)
    return a1, a2, a3, (2 * s2 - sx) / (s2 - sx) * xi, (s2 - sx) / xi**2 * a1


def hand_psi(x: float, xi: float = 0.5, a3: float = 1.0) -> float:
    """``Psi(x) = sign(x) f(x)`` of (2.5) with ``f`` of (2.6)-(2.9) written out."""
    a1, a2, _, a4, a5 = hand_alpha(xi, a3)
    ax = abs(x)
    if ax < xi:
        fx = -(a2 / xi**2 + a5) * ax * ax + (a2 * (2 / xi + 1) + a4 * a5) * ax
    elif ax < 1:
        fx = a2 * (ax + 1) + a1 * math.sin(ax) ** 2
    else:
        fx = a3 * ax ** (2 / 3)
    return math.copysign(fx, x) if x else 0.0


def hand_pi0(xi: float = 0.5, a3: float = 1.0) -> float:
    """``Pi(0) = alpha_2 (2 / xi + 1) + alpha_4 alpha_5`` of (3.5)."""
    _, a2, _, a4, a5 = hand_alpha(xi, a3)
    return a2 * (2 / xi + 1) + a4 * a5


def frozen(*arrays):
    copies = [a.copy() for a in arrays]
    return lambda: all(np.array_equal(a, c) for a, c in zip(arrays, copies, strict=True))


def pair(v):
    """Two finite floats (a NumPy float64 is a float; an int, a complex or a string is not)."""
    return (isinstance(v, tuple) and len(v) == 2
            and all(isinstance(x, float) and math.isfinite(x) for x in v))


def test_pair_refuses_what_is_not_two_floats():
    assert pair((1.0, np.float64(2.0)))
    for bad in [(1, 2.0), (1.0,), [1.0, 2.0], (1.0, "2"), (1.0, math.nan), (1.0, 2j)]:
        assert not pair(bad)


def flat(v) -> np.ndarray:
    """Every number of a (nested) tuple / array output, in order."""
    if isinstance(v, (tuple, list)):
        return np.concatenate([flat(x) for x in v]) if v else np.zeros(0)
    return np.atleast_1d(np.asarray(v, dtype=float)).ravel()


def dispatch_agrees(name, code, fn, *args, state=None):
    """The compiled dispatch kernel at ``code`` (the one :func:`etsmc.dispatch.codes` gives the
    component) returns (and leaves in ``state``, the array the kernel updates in place) what the
    component's own plain Python function does."""
    if not JIT:
        pytest.skip("numba not available")
    copies = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    want = flat(python_function(fn)(*args))
    got = flat(compiled(name)(code, *copies))
    assert want.shape == got.shape
    assert np.allclose(want, got, rtol=1e-12, atol=1e-14, equal_nan=True)
    if state is not None:
        assert np.allclose(args[state], copies[state], rtol=1e-12, atol=1e-14)


def combo_codes(controller=None, observer=None, trigger=None, sensor=None, actuator=None,
                plant=None):
    return dict(zip(dispatch.CODE_ORDER, dispatch.codes(
        controller or CONTROLLERS["proposed"](), observer or OBSERVERS["adaptive"](),
        trigger or TRIGGERS["every_step"](), sensor or IdealSensor(), actuator or IdealActuator(),
        plant or KinematicPlant()), strict=True))


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_contract(name):
    ctrl = CONTROLLERS[name]()
    p = ctrl.pack(CTX)
    assert p.dtype == np.float64 and p.ndim == 1
    x0 = ctrl.initial_state(CTX)
    assert x0.dtype == np.float64 and x0.ndim == 1
    x = x0.copy()
    unchanged = frozen(p, REF)
    V, s_c, x1 = ctrl.compute(p, x, 1.0, 0.01, E, REF, D_HAT)
    assert x1 is x  # the state is updated in place
    s = ctrl.surface(p, x1, E, REF)
    assert pair(V) and pair(s) and x1.shape == x0.shape
    assert np.allclose(s_c, s, rtol=1e-14, atol=0)  # compute reports the same sliding variable
    assert unchanged()
    V2, _, x2 = ctrl.compute(p, x0.copy(), 1.0, 0.01, E, REF, D_HAT)
    assert V == V2 and np.array_equal(x1, x2)  # deterministic
    codes = combo_codes(controller=ctrl)
    dispatch_agrees("controller_compute", codes["controller_compute"], ctrl.compute, p,
                    x0.copy(), 1.0, 0.01, E, REF, D_HAT, state=1)
    dispatch_agrees("controller_surface", codes["controller_surface"], ctrl.surface, p,
                    x1, E, REF)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_at_zero_error_commands_the_reference_less_the_estimate(name):
    """At ``E = 0`` the error dynamics (2.4) stay at rest only with ``v + d_1 = v_r`` and
    ``omega + d_2 = omega_r``: with the estimate equal to ``d`` every controller must command
    ``(v_r - d_hat_1, omega_r - d_hat_2)``."""
    ctrl = CONTROLLERS[name]()
    p = ctrl.pack(CTX)
    for vr, wr, dh in ((0.7, 0.6, (0.05, -0.02)), (0.3, -0.4, (-0.1, 0.2))):
        ref = np.array([0.0, 0.0, 0.0, vr, wr, 0.0, 0.0])
        x = ctrl.initial_state(ctx(E0=np.zeros(3), ref0=ref))
        V, s, _ = python_function(ctrl.compute)(p, x, 2.0, 0.01, (0.0, 0.0, 0.0), ref, dh)
        assert float(V[0]) == pytest.approx(vr - dh[0], abs=1e-12)
        assert float(V[1]) == pytest.approx(wr - dh[1], abs=1e-12)
        assert np.allclose(s, 0.0, atol=1e-15)


@pytest.mark.parametrize("name", ["proposed", "proposed_et"])
def test_proposed_command_at_a_designed_error_is_the_hand_derived_3_29(name):
    """``E = (E_x, 0, 0)``: ``s = (E_x, 0)``, ``Psi(0) = 0``, ``a`` multiplies ``sin 0 = 0``,
    ``b = lambda omega_r E_x Pi(0)``, so (3.29) gives ``u_1 = v_r + beta_1 sw(E_x) + k E_x +
    k_s^2 E_x / (k_s |E_x| + exp(-lambda_s t))``, ``u_2 = omega_r`` and
    ``V = (u_1 + b u_2, u_2) - d_hat`` (``-B^-1 u``, ``B^-1 = [[-1, -b], [0, -1]]``); (3.42)'s
    ``beta_1 = |E_x| + beta_3``."""
    ctrl = CONTROLLERS[name]()
    p = ctrl.pack(CTX)
    ex, t, vr, wr = 0.02, 3.0, 0.7, 0.6
    ref = np.array([0.0, 0.0, 0.0, vr, wr, 0.0, 0.0])
    beta1 = ctrl.beta1 if name == "proposed" else ctrl.beta3 + abs(ex)
    width = ctrl.switching_width
    sw = max(-1.0, min(1.0, ex / width))  # the boundary layer clip(s / width, -1, 1)
    smooth = ctrl.k_s**2 / (ctrl.k_s * abs(ex) + math.exp(-ctrl.lam_s * t))
    u1 = vr + beta1 * sw + ctrl.k * ex + smooth * ex
    u2 = wr
    b = SURF.lam * wr * ex * hand_pi0()
    V, s, _ = python_function(ctrl.compute)(p, np.zeros(0), t, 0.01, (ex, 0.0, 0.0), ref, D_HAT)
    assert s == (pytest.approx(ex, abs=1e-15), 0.0)
    assert V[0] == pytest.approx(u1 + b * u2 - D_HAT[0], rel=1e-13)
    assert V[1] == pytest.approx(u2 - D_HAT[1], rel=1e-13)


@pytest.mark.parametrize("name", sorted(OBSERVERS))
def test_observer_contract(name):
    obs = OBSERVERS[name]()
    p = obs.pack(CTX)
    z = obs.initial_state(CTX)
    assert p.dtype == np.float64 and z.dtype == np.float64 and z.ndim == 1
    unchanged = frozen(p, z, REF)
    z_pre = np.full_like(z, np.nan)
    d_hat, r = obs.estimate(p, z, 0.5, E, REF, 0.01, z_pre)
    assert pair(d_hat) and len(r) == 2
    assert np.all(np.isfinite(z_pre))  # every entry of the output buffer is written
    assert unchanged()

    def commit(V):
        buf = z_pre.copy()
        out = obs.commit(p, buf, V, 0.01)
        assert out is buf or np.shares_memory(out, buf) or out.size == 0  # completed in place
        return buf

    z1 = commit((0.7, 0.6))
    assert z1.shape == z.shape and np.all(np.isfinite(z1))
    # The command enters linearly: two commits differ by dt times the input term.
    unit = commit((1.0, 0.0)) - commit((0.0, 0.0))
    assert np.allclose(commit((1.7, 0.6)) - z1, unit, rtol=1e-9, atol=1e-15)
    codes = combo_codes(observer=obs)
    dispatch_agrees("observer_estimate", codes["observer_estimate"], obs.estimate, p, z,
                    0.5, E, REF, 0.01, np.zeros_like(z), state=6)
    dispatch_agrees("observer_commit", codes["observer_commit"], obs.commit, p,
                    z_pre.copy(), (0.7, 0.6), 0.01, state=1)


def test_null_observer_estimates_zero():
    obs = OBSERVERS["none"]()
    d_hat, r = python_function(obs.estimate)(obs.pack(CTX), np.zeros(0), 1.0, E, REF, 0.01,
                                             np.zeros(0))
    assert d_hat == (0.0, 0.0) and all(math.isnan(x) for x in r)


def test_adaptive_observer_estimate_and_step_at_a_designed_state():
    """``E = (E_x, 0, 0)``: ``s = (E_x, 0)``; with ``s_hat = s - e``, ``I = sigma - e``,
    (3.6) gives ``Delta_hat_i = kappa_1i Psi(e_i) + (kappa_2i + r_i) sat(sigma_i)`` (here
    ``|sigma_i| >= iota``: ``sat = sign``), ``r_i = r_0i + rho_i`` (3.23) and
    ``d_hat = B^-1 Delta_hat = (-Delta_hat_1 - b Delta_hat_2, -Delta_hat_2)`` with
    ``b = lambda omega_r E_x Pi(0)`` (3.4); the forward-Euler step advances
    ``I`` by ``dt kappa_1 Psi(e)``, ``u_eq`` by ``dt mu_1 Psi(-(kappa_2 + r) sat(sigma) - u_eq)``
    (3.22), ``rho`` by ``-dt mu_2 Psi(r - |u_eq| / mu_3 - epsilon)`` (3.23)."""
    obs = OBSERVERS["adaptive"]()
    p = obs.pack(CTX)
    ex, wr, dt = 0.04, 0.6, 0.01
    e, sigma, ueq, rho = (0.03, -0.02), (0.15, -0.4), (0.1, -0.05), (0.2, 0.15)
    z = np.array([ex - e[0], 0.0 - e[1], sigma[0] - e[0], sigma[1] - e[1], *ueq, *rho, 0.0])
    out = np.empty(9)
    d_hat, r = python_function(obs.estimate)(p, z.copy(), 0.0, (ex, 0.0, 0.0), REF, dt, out)
    rr = [obs.r0[i] + rho[i] for i in range(2)]
    sat = [math.copysign(1.0, v) for v in sigma]
    dh = [obs.kappa1[i] * hand_psi(e[i]) + (obs.kappa2[i] + rr[i]) * sat[i] for i in range(2)]
    b = SURF.lam * wr * ex * hand_pi0()
    assert r == (pytest.approx(rr[0]), pytest.approx(rr[1]))
    assert d_hat[0] == pytest.approx(-dh[0] - b * dh[1], rel=1e-12)
    assert d_hat[1] == pytest.approx(-dh[1], rel=1e-12)
    assert out[8] == pytest.approx(b, rel=1e-12)
    for i in range(2):
        assert out[2 + i] == pytest.approx(z[2 + i] + dt * obs.kappa1[i] * hand_psi(e[i]))
        arg = -(obs.kappa2[i] + rr[i]) * sat[i] - ueq[i]
        assert out[4 + i] == pytest.approx(ueq[i] + dt * obs.mu1[i] * hand_psi(arg))
        zeta = rr[i] - abs(ueq[i]) / obs.mu3[i] - obs.epsilon[i]
        assert out[6 + i] == pytest.approx(rho[i] - dt * obs.mu2[i] * hand_psi(zeta))
    # the three pieces of f were used: |e| < xi, xi <= |arg| < 1 or beyond, |zeta| as it falls
    assert {abs(e[0]) < 0.5, abs(-(obs.kappa2[0] + rr[0]) - ueq[0]) >= 1.0} == {True}


@pytest.mark.parametrize("name", sorted(TRIGGERS))
def test_trigger_contract(name):
    trig = TRIGGERS[name]()
    p, w = trig.pack(CTX), trig.initial_state(CTX)
    assert p.dtype == np.float64 and w.dtype == np.float64
    unchanged = frozen(p)
    event, w1 = trig.check(p, w.copy(), 0.1, E, (0.0, 0.0), E, (0.0, 0.0), REF)
    assert type(event) in (bool, np.bool_) and w1.shape == w.shape
    assert unchanged()
    codes = combo_codes(trigger=trig)
    dispatch_agrees("trigger_check", codes["trigger_check"], trig.check, p, w.copy(), 0.1,
                    E, (0.0, 0.0), E, (0.0, 0.0), REF, state=1)


def _fires(trig, E_now, d_now, E_sent, d_sent, ref=REF, dt=0.01):
    p, w = trig.pack(ctx(dt=dt)), trig.initial_state(CTX)
    return bool(python_function(trig.check)(p, w, 1.0, E_now, d_now, E_sent, d_sent, ref)[0])


def test_article_trigger_fires_just_above_its_threshold_3_43_3_44():
    """``eta = |dE_x| + (2 lambda omega_m alpha_3 / xi^2) |dE_y| + |dE_theta| + |dd_1| +
    |dd_2|`` (3.43), weight ``2 * 1 * 0.6 * 1 / 0.25 = 4.8``; an event when ``eta > delta``
    (3.44)."""
    trig = TRIGGERS["article"](delta=0.02, omega_m=0.6)
    sent_E, sent_d = (0.1, -0.05, 0.2), (0.01, 0.02)
    rest = 4.8 * 0.001 + 0.002 + 0.003 + 0.001  # the E_y, E_theta and estimate differences
    for gap, fires in ((0.02 - rest - 1e-9, False), (0.02 - rest + 1e-9, True)):
        now_E = (sent_E[0] + gap, sent_E[1] - 0.001, sent_E[2] + 0.002)
        now_d = (sent_d[0] - 0.003, sent_d[1] + 0.001)
        assert _fires(trig, now_E, now_d, sent_E, sent_d) is fires
    # a heading difference across +-pi is the short way round (wrapped): no event
    assert _fires(trig, (0.0, 0.0, math.pi - 0.005), (0.0, 0.0),
                  (0.0, 0.0, -math.pi + 0.005), (0.0, 0.0)) is False


def test_every_step_and_periodic_triggers_fire_on_their_schedule():
    assert all(_fires(TRIGGERS["every_step"](), E, D_HAT, E, D_HAT) for _ in range(3))
    trig = TRIGGERS["periodic"](period=0.03)  # 3 steps of 0.01 s
    p, w = trig.pack(CTX), trig.initial_state(CTX)
    seen = []
    for k in range(7):
        event, w = python_function(trig.check)(p, w, 0.01 * k, E, D_HAT, E, D_HAT, REF)
        seen.append(bool(event))
    assert seen == [False, False, True, False, False, True, False]


def test_nath_trigger_threshold_widens_at_the_singularity():
    """Reconstruction (D15): ``beta = |dx_e| + |dy_e| + c_3 |dtheta_e|`` against
    ``alpha + varpi (1 - min(|Delta|, lambda) / lambda)``, ``Delta = lambda + v_r x_e / (1 +
    y_e^2)``: ``alpha = 0.05`` where ``|Delta| >= lambda``, ``alpha + varpi = 0.55`` where
    ``Delta = 0`` (``lambda = 2``: the threshold divides ``|Delta|`` by it)."""
    trig = TRIGGERS["nath"](lam=2.0)
    sent = (0.0, 0.0, 0.0)
    for gap, fires in ((0.05 - 1e-9, False), (0.05 + 1e-9, True)):
        assert _fires(trig, (gap / 2, 0.0, gap / 2), (0.0, 0.0), sent, (0.0, 0.0)) is fires
    y = 0.3
    x_sing = -trig.lam * (1 + y * y) / REF[3]  # Delta = 0 at the measured error
    at = (x_sing, y, 0.0)
    assert _fires(trig, at, (0.0, 0.0), (x_sing - 0.5, y, 0.0), (0.0, 0.0)) is False
    assert _fires(trig, at, (0.0, 0.0), (x_sing - 0.56, y, 0.0), (0.0, 0.0)) is True
    assert _fires(trig, (0.5, 0.0, 0.0), (0.0, 0.0), sent, (0.0, 0.0)) is True  # Delta = 2.35
    # half-way: Delta = lambda / 2 widens the threshold by varpi / 2 = 0.25, to 0.30
    half = (-trig.lam / 2 / REF[3], 0.0, 0.0)
    assert _fires(trig, half, (0.0, 0.0), (half[0] - 0.29, 0.0, 0.0), (0.0, 0.0)) is False
    assert _fires(trig, half, (0.0, 0.0), (half[0] - 0.31, 0.0, 0.0), (0.0, 0.0)) is True


def test_dispatch_chains_call_the_kernel_of_each_code():
    """Each dispatch kernel's ``if`` chain is generated from its table: at every code it must run
    that table entry. Two designed samples tell the four triggers apart: an estimate
    that moved by 0.6 (the article's rule counts it, Nath's does not) and an ``E_x`` that moved by
    0.1 (above Nath's 0.05, below the article's ``delta = 0.5``); the periodic rule (3 steps)
    waits, every-step fires."""
    if not JIT:
        pytest.skip("numba not available")
    trigs = [TRIGGERS["every_step"](), TRIGGERS["periodic"](period=0.03),
             TRIGGERS["article"](delta=0.5), TRIGGERS["nath"]()]
    samples = [((0.0, 0.0, 0.0), (0.6, 0.0)), ((0.1, 0.0, 0.0), (0.0, 0.0))]
    outs = []
    for trig in trigs:
        code = dispatch.table("trigger", "check").index(trig.check)
        p = trig.pack(CTX)
        got, want = [], []
        for E_now, d_now in samples:
            args = (p, trig.initial_state(CTX), 0.1, E_now, d_now, (0.0, 0.0, 0.0), (0.0, 0.0), REF)
            got.append(bool(compiled("trigger_check")(code, *args)[0]))
            want.append(bool(python_function(trig.check)(*args)[0]))
        assert got == want
        outs.append(tuple(want))
    assert outs == [(True, True), (False, False), (True, False), (False, True)]


def test_every_kernel_has_its_own_code():
    """Each dispatch table lists distinct kernels, every registered combination gets a code for
    every role, and the codes of a combination with a noisy sensor and a limited actuator reach
    those (on inputs where the ideal ones would answer differently)."""
    for table in dispatch.tables().values():
        assert len(set(map(id, table))) == len(table)
    for c in CONTROLLERS.values():
        for o in OBSERVERS.values():
            for t in TRIGGERS.values():
                assert len(combo_codes(c, o, t)) == len(dispatch.CODE_ORDER)
    if not JIT:
        pytest.skip("numba not available")
    sen = SENSORS["noisy"](noise_std=(0.1, 0.2, 0.3))
    act = ACTUATORS["limited"](v_max=0.5)
    kc = combo_codes(sensor=sen, actuator=act, plant=COMPILED_PLANTS["kinematic"]())
    q, noise = (0.4, -0.2, 0.1), (1.0, -1.0, 0.5)
    meas = compiled("sensor_measure")(kc["sensor_measure"], sen.pack(CTX),
                                      sen.initial_state(ctx(q0=np.zeros(3))), 0, q, noise)
    assert np.allclose(meas, (0.5, -0.4, 0.25))  # q + sigma noise, not the ideal q
    V = compiled("actuator_apply")(kc["actuator_apply"], act.pack(CTX), act.initial_state(CTX),
                                   0.0, (0.9, 0.2), 0.01)
    assert np.allclose(V, (0.5, 0.2))  # clipped to v_max, not passed through
    assert kc["plant_step"] == dispatch.table("plant", "step").index(
        COMPILED_PLANTS["kinematic"].step)
    ideal = combo_codes()
    # the ideal stages pass their input through: the loop skips them (code -1)
    assert ideal["sensor_measure"] == ideal["actuator_apply"] == -1
    assert kc["sensor_measure"] >= 0 and kc["actuator_apply"] >= 0


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_sensor_contract(name):
    sen = SENSORS[name]()
    p, w = sen.pack(CTX), sen.initial_state(ctx(q0=np.array([0.1, 0.2, 0.3])))
    assert p.dtype == np.float64 and w.dtype == np.float64
    q = (0.4, -0.2, 0.1)
    qm = sen.measure(p, w.copy(), 0, q, (0.0, 0.0, 0.0))
    assert np.allclose(qm, q)  # default parameters: no noise, no quantisation
    code = dispatch.table("sensor", "measure").index(sen.measure)  # the table's, even ideal's
    dispatch_agrees("sensor_measure", code, sen.measure, p, w.copy(), 3, q,
                    (0.5, -1.0, 2.0), state=1)


@pytest.mark.parametrize("name", sorted(ACTUATORS))
def test_actuator_contract(name):
    act = ACTUATORS[name]()
    p, w = act.pack(CTX), act.initial_state(CTX)
    assert p.dtype == np.float64 and w.dtype == np.float64 and p[0] in (0.0, 1.0, 2.0)
    V = (0.7, -0.4)
    assert np.allclose(act.apply(p, w.copy(), 1.0, V, 0.01), V)  # default: no limit, no fault
    code = dispatch.table("actuator", "apply").index(act.apply)  # the table's, even ideal's
    dispatch_agrees("actuator_apply", code, act.apply, p, w.copy(), 1.0, V, 0.01,
                    state=1)


@pytest.mark.parametrize("name", sorted(COMPILED_PLANTS))
def test_plant_contract(name):
    from etsmc.integrators import RK4

    plant = COMPILED_PLANTS[name]()
    p, x = plant.pack(CTX), plant.initial_state(ctx(q0=np.zeros(3)))
    assert p.dtype == np.float64 and x.dtype == np.float64 and x.shape[0] >= 3
    dist = np.zeros((2, 2, 4))
    scratch = np.empty((4, 5))
    x1, x2 = x.copy(), x.copy()
    plant.step(p, x1, (0.5, 0.2), 0.01, RK4.a, RK4.b, dist, 0, scratch)
    code = combo_codes(plant=plant)["plant_step"]
    if not JIT:
        pytest.skip("numba not available")
    compiled("plant_step")(code, p, x2, (0.5, 0.2), 0.01, RK4.a, RK4.b, dist, 0, scratch)
    assert np.array_equal(x1, x2) and np.all(np.isfinite(x1)) and x1[0] > 0.0


def test_every_registered_kind_is_a_scenario_choice():
    for section, registry in (("controller", CONTROLLERS), ("observer", OBSERVERS),
                              ("trigger", TRIGGERS), ("sensor", SENSORS),
                              ("actuator", ACTUATORS), ("plant", COMPILED_PLANTS)):
        for name in registry:
            sc = Scenario.model_validate({section: {"kind": name}})
            assert getattr(sc, section).name == name
