"""The loop's stages: sensor, actuator (limits, faults), plants (kinematic, dynamic), the Python
stepped driver, and every shipped scenario unchanged by the staging."""

import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import etsmc
from etsmc.actuators.limited import Fault, LimitedActuator, limited_apply
from etsmc.components.contract import Context
from etsmc.engine import run, run_stepped
from etsmc.plants.dynamic import DynamicPlant, dynamic_rate
from etsmc.sensors.noisy import NoisySensor, noisy_measure
from etsmc.simulate import build_loop

REGRESSION = Path(__file__).parent / "regression"
sys.path.insert(0, str(REGRESSION))
import shipped  # noqa: E402

CTX = Context(dt=0.01, n_steps=1, surface=None)
"""A packing context (the step of 0.01 s; these components read nothing else)."""


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def case1(**changes):
    return etsmc.load_scenario("exp1_case1").replace(**changes)


@pytest.mark.parametrize("name", shipped.SCENARIOS)
def test_shipped_scenarios_keep_their_numbers(name):
    """Bit for bit what the engine before the stages computed (``shipped.py`` at 034ab8e)."""
    expected = json.loads((REGRESSION / "shipped_before_stages.json").read_text())[name]
    got = shipped.fingerprint(etsmc.simulate(etsmc.load_scenario(name)))
    assert got == expected


def test_ideal_stages_log_what_the_controller_saw_and_applied():
    res = etsmc.simulate(case1(**{"simulation.duration": 5.0}))
    assert np.array_equal(res.E_meas, res.E) and np.array_equal(res.V_applied, res.V)


def test_noisy_sensor_statistics_quantisation_and_rate():
    sigma = (0.01, 0.02, 0.005)
    sc = case1(sensor={"kind": "noisy", "noise_std": list(sigma), "seed": 3},
               **{"simulation.duration": 20.0})
    res = etsmc.simulate(sc)
    # the error of the measured pose differs from the true one by the rotated noise: compare
    # the heading channel (not rotated) and the norm of the position channels
    dth = res.E_meas[:, 2] - res.E[:, 2]
    assert np.std(dth) == pytest.approx(sigma[2], rel=0.05)
    dpos = np.hypot(*(res.E_meas[:, :2] - res.E[:, :2]).T)
    assert np.sqrt(np.mean(dpos**2)) == pytest.approx(math.hypot(sigma[0], sigma[1]), rel=0.05)
    again = etsmc.simulate(sc)
    assert np.array_equal(again.E_meas, res.E_meas)  # seeded
    # quantisation and rate, on the kernel itself
    p = NoisySensor(quantization=(0.1, 0.1, 0.05), period=0.05).pack(CTX)
    w = np.zeros(3)
    for k, q in enumerate([(0.26, -0.31, 0.12), (5.0, 5.0, 5.0)]):
        got = noisy_measure(p, w, k * 5, q, (0.0, 0.0, 0.0))
        assert np.allclose(got, [0.3, -0.3, 0.1] if k == 0 else [5.0, 5.0, 5.0])
    held = noisy_measure(p, w, 11, (9.0, 9.0, 9.0), (0.0, 0.0, 0.0))
    assert np.allclose(held, [5.0, 5.0, 5.0])  # step 11 is no measurement instant (every 5)


def test_actuator_limits_hold():
    act = LimitedActuator(v_max=1.0, omega_max=2.0, wheel_speed_max=15.0, accel_max=3.0,
                          alpha_max=6.0)
    sc = case1(actuator=act.__dict__ | {"faults": []}, **{"simulation.duration": 10.0})
    res = etsmc.simulate(sc)
    v, om = res.V_applied[:-1].T
    assert np.max(np.abs(v)) <= 1.0 + 1e-12 and np.max(np.abs(om)) <= 2.0 + 1e-12
    r, L = act.wheel_radius, act.track_width
    assert np.max(np.abs((v + om * L / 2) / r)) <= 15.0 + 1e-9
    assert np.max(np.abs((v - om * L / 2) / r)) <= 15.0 + 1e-9
    dt = sc.simulation.dt
    free = np.max(np.abs(np.column_stack([(v + om * L / 2) / r, (v - om * L / 2) / r])),
                  axis=1)[1:] < 15.0 - 1e-9  # steps the wheel limit did not scale down
    assert np.max(np.abs(np.diff(v))[free]) <= 3.0 * dt + 1e-12
    assert np.max(np.abs(np.diff(om))[free]) <= 6.0 * dt + 1e-12
    assert np.any(np.abs(res.V - res.V_applied) > 1e-6)  # the controller asked for more


@pytest.mark.parametrize("kind,value,right,left", [("effectiveness", 0.5, 0.5, 1.0),
                                                     ("bias", 2.0, None, 1.0),
                                                     ("stuck", 0.0, 0.0, 1.0)])
def test_faults_act_on_their_wheel_from_their_start(kind, value, right, left):
    act = LimitedActuator(faults=(Fault(kind=kind, wheel="right", start=1.0, value=value),))
    p, w = act.pack(CTX), act.initial_state(CTX)
    r, L = act.wheel_radius, act.track_width
    V = (0.5, 0.4)
    assert np.allclose(limited_apply(p, w, 0.5, V, 0.01), V)  # before its start
    v, om = limited_apply(p, w, 1.0, V, 0.01)
    wr, wl = (v + om * L / 2) / r, (v - om * L / 2) / r
    wr0, wl0 = (V[0] + V[1] * L / 2) / r, (V[0] - V[1] * L / 2) / r
    assert wl == pytest.approx(wl0)
    assert wr == pytest.approx(wr0 + value if kind == "bias" else wr0 * right)


def test_a_free_wheel_needs_a_plant_with_dynamics():
    free = {"kind": "limited", "faults": [{"kind": "free", "wheel": "left", "start": 2.0}]}
    with pytest.raises(etsmc.ScenarioError, match="free"):
        case1(actuator=free)
    sc = case1(actuator=free, plant={"kind": "dynamic"}, **{"simulation.duration": 6.0})
    res = etsmc.simulate(sc)
    assert res.status in ("ok", "degraded", "diverged")
    healthy = etsmc.simulate(sc.replace(actuator={"kind": "limited"}))
    after = res.t > 3.0
    assert np.max(np.abs(res.E[after, :2] - healthy.E[after, :2])) > 1e-3  # it matters


def test_dynamic_plant_against_an_adaptive_solver():
    """One held set-point from rest: the RK4 step of the engine against scipy's DOP853."""
    plant = DynamicPlant()
    p = plant.pack(CTX)
    V, d = (0.6, 0.8), (0.05, -0.1)
    sc = case1(plant={"kind": "dynamic"}, disturbance={"d1": {"constant": d[0]},
                                                       "d2": {"constant": d[1]}},
               **{"simulation.duration": 1.0, "simulation.dt": 0.001})
    lp = build_loop(sc)
    dist = np.empty((2, 2, 4))
    dist[0], dist[1] = d
    x = plant.initial_state(CTX)
    scratch = np.empty((4, 5))
    for k in range(1000):
        plant.step(p, x, V, 0.001, lp.tableau.a, lp.tableau.b, np.repeat(dist[:, :1], 1001, 1), k,
                   scratch)
    sol = solve_ivp(lambda t, s: dynamic_rate(p, t, tuple(s), V, d), (0.0, 1.0),
                    np.zeros(5), method="DOP853", rtol=1e-12, atol=1e-12)
    assert np.allclose(x, sol.y[:, -1], atol=1e-9)
    # the velocity loop reaches its set-point with the documented time constant
    tau = p[0] * plant.wheel_radius**2 / (2 * plant.motor_gain)
    assert x[3] == pytest.approx(V[0], rel=1e-3) and 1e-3 < tau < 0.05


def test_dynamic_limited_scenario_tracks():
    res = etsmc.simulate(etsmc.load_scenario("dynamic_limited"))
    assert res.ok
    late = res.t >= 30.0
    assert np.max(np.hypot(res.E[late, 0], res.E[late, 1])) < 1e-3


def test_observer_seeing_the_commanded_input_winds_up_under_saturation():
    """The documented choice: with wheel limits, an observer that is told the commanded (not the
    limited or applied) command takes the deficit for a disturbance and the loop breaks down."""
    act = {"kind": "limited", "wheel_speed_max": 30.0}
    seen = {o: etsmc.simulate(case1(actuator=act | {"observer_sees": o},
                                    **{"simulation.duration": 40.0}))
            for o in ("limited", "applied", "commanded")}
    assert seen["limited"].ok and seen["applied"].ok
    assert seen["commanded"].status != "ok"


class KinematicPython:
    """The kinematic plant (2.1) stepped from Python, for the stepped driver."""

    def __init__(self, tableau):
        self.tab = tableau

    def reset(self, q0, velocity=None):
        self.x = np.array(q0, dtype=float)
        self.k = 0

    def pose(self):
        return tuple(self.x)

    def step(self, V, d, dt):
        from etsmc.plants.kinematic import kinematic_step

        dist = np.empty((2, 1, len(self.tab.b)))
        dist[0], dist[1] = d
        kinematic_step(np.zeros(0), self.x, V, dt, self.tab.a, self.tab.b, dist, 0,
                       np.empty((len(self.tab.b), 5)))


def test_stepped_driver_runs_the_same_order_of_operations():
    """With a constant disturbance (held exactly over a step), the Python-stepped driver and the
    compiled loop compute the same run."""
    sc = case1(disturbance={"d1": {"constant": 0.1}, "d2": {"constant": -0.2}},
               trigger={"kind": "article"}, **{"simulation.duration": 10.0})
    lp = build_loop(sc)
    a = run(lp)
    b = run_stepped(lp, KinematicPython(lp.tableau))
    assert np.allclose(a.E, b.E, rtol=0, atol=1e-12)
    assert np.array_equal(a.event, b.event)


def test_mujoco_scenario_tracks_close_to_the_kinematic_plant():
    pytest.importorskip("mujoco")
    sc = etsmc.load_scenario("mujoco_circle").replace(**{"simulation.duration": 20.0})
    mj = etsmc.simulate(sc)
    kin = etsmc.simulate(sc.replace(plant={"kind": "kinematic"}))
    assert mj.ok
    # measured 2.2e-3 m over 60 s (docs/mujoco.md): wheel lag through kv and contact scrub
    assert np.max(np.hypot(*(mj.q[:, :2] - kin.q[:, :2]).T)) < 1e-2


def test_an_unknown_fault_reaches_the_observer_as_a_disturbance():
    """Told the limited command before the fault (the default), the observer sees a loss of
    effectiveness as a matched disturbance and the loop recovers better than when it is told the
    faulty wheel's real speed (then nothing looks wrong to it)."""
    fault = [{"kind": "effectiveness", "wheel": "right", "start": 20.0, "value": 0.5}]
    err = {}
    for sees in ("limited", "applied"):
        res = etsmc.simulate(case1(actuator={"kind": "limited", "faults": fault,
                                             "observer_sees": sees}))
        late = res.t >= 40.0
        err[sees] = float(np.max(np.hypot(res.E[late, 0], res.E[late, 1])))
    assert err["limited"] < 0.2 * err["applied"]


def test_settings_that_do_less_than_they_seem_are_said_once():
    """Two faults on one wheel compose (they were accepted without a word), and a quantisation
    below round-off changes nothing: each a StageWarning in one line; distinct wheels and a
    real quantisation say nothing."""
    import warnings

    from etsmc.params import StageWarning

    sc = etsmc.load_scenario("dynamic_limited")
    two = [{"kind": "effectiveness", "wheel": "right", "start": 1.0, "value": 0.5},
           {"kind": "bias", "wheel": "right", "start": 2.0, "value": 1.0}]
    with pytest.warns(StageWarning, match=r"^actuator.faults.1 and actuator.faults.0 both act on "
                      r"the right wheel from t = 2 s: they compose"):
        sc.replace(**{"actuator.faults": two})
    with pytest.warns(StageWarning, match=r"sensor.quantization of y = 1e-20 is finer than the "
                      r"round-off"):
        sc.replace(**{"sensor": {"kind": "noisy", "quantization": [0.0, 1e-20, 0.0]}})
    with warnings.catch_warnings():
        warnings.simplefilter("error", StageWarning)
        sc.replace(**{"actuator.faults": [two[0], {**two[1], "wheel": "left"}],
                      "sensor": {"kind": "noisy", "quantization": [0.001, 0.001, 0.0]}})
