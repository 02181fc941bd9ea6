"""The online tracker (etsmc.online): stepping a scenario through it reproduces etsmc.simulate,
its state survives JSON, bad input leaves it unchanged, and the two-computer split matches it."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

import etsmc
from etsmc.dispatch import plant_step
from etsmc.engine import disturbance_table
from etsmc.online import PACKET_STRUCT, ActuatorSide, Command, Packet, SensorSide, Tracker
from etsmc.simulate import build_loop

TOL = 1e-12


class KernelPlant:
    """A compiled plant stepped from Python, as :func:`etsmc.engine.run_loop` steps it."""

    def __init__(self, lp):
        self.lp, self.dist, self.kc = lp, disturbance_table(lp), lp.kernel_codes()
        self.x = lp.plant_state()
        self.scratch = np.empty((len(lp.tableau.b), 5))

    def pose(self):
        return self.x[:3]

    def step(self, k, V):
        lp = self.lp
        plant_step(self.kc[7], lp.plant_p, self.x, V, lp.dt, lp.tableau.a, lp.tableau.b,
                   self.dist, k, self.scratch)


class MujocoStepped:
    """MuJoCo's plant, stepped as :func:`etsmc.engine.run_stepped` steps it."""

    def __init__(self, sc, lp):
        from etsmc.plants.mujoco import MujocoPlant

        self.lp, self.dist = lp, disturbance_table(lp)
        self.plant = MujocoPlant.from_spec(sc.plant, lp.dt)
        self.plant.reset(np.asarray(lp.q0, dtype=float), velocity=sc.robot.initial_velocity)

    def pose(self):
        return np.array(self.plant.pose())

    def step(self, k, V):
        self.plant.step(V, (float(self.dist[0, k, 0]), float(self.dist[1, k, 0])), self.lp.dt)


def plant_of(sc, lp):
    if sc.plant.kind == "mujoco":
        pytest.importorskip("mujoco")
        return MujocoStepped(sc, lp)
    return KernelPlant(lp)


def closed_loop(sc, tracker=None, n=None, on_step=None):
    """Step ``sc``'s plant with the tracker's commands; the logged arrays."""
    lp = build_loop(sc)
    plant = plant_of(sc, lp)
    tr = tracker or Tracker.from_scenario(sc)
    n = n or lp.n_steps + 1
    out = {"q": np.zeros((n, 3)), "V_applied": np.zeros((n, 2)), "event": np.zeros(n, bool),
           "s": np.zeros((n, 2)), "d_hat": np.zeros((n, 2)), "E_meas": np.zeros((n, 3)),
           "lost": np.zeros(n, bool)}
    for k in range(n):
        if on_step is not None:
            tr = on_step(k, tr)
        q = plant.pose()
        c = tr.step(k * lp.dt, q)
        out["q"][k] = q
        out["V_applied"][k] = c.v, c.omega
        out["event"][k], out["lost"][k] = c.sent, c.lost
        out["s"][k], out["d_hat"][k], out["E_meas"][k] = c.s, c.d_hat, c.E
        plant.step(k, (c.v, c.omega))
    return out


def assert_same(sc, out):
    res = etsmc.simulate(sc, checks=False)
    m = len(res.t)
    assert m == len(out["q"]), f"simulate logged {m} instants, the tracker {len(out['q'])}"
    for name in ("q", "V_applied", "s", "d_hat", "E_meas"):
        a, b = out[name][:m], getattr(res, name)
        both_nan = np.isnan(a) & np.isnan(b)
        err = float(np.max(np.where(both_nan, 0.0, np.abs(a - b))))
        assert err <= TOL, f"{sc.name}: {name} differs by {err:.3g}"
    assert np.array_equal(out["event"][:m], res.event)
    assert np.array_equal(out["lost"][:m], res.lost)


def short(sc, duration=3.0):
    return sc.replace(**{"simulation.duration": min(duration, sc.simulation.duration)})


@pytest.mark.parametrize("name", etsmc.shipped_scenarios())
def test_every_shipped_scenario_reproduces_simulate(name):
    sc = short(etsmc.load_scenario(name))
    assert_same(sc, closed_loop(sc))


CONTROLLERS = ["proposed", "proposed_et", "fsmc", "fc", "nath"]
OBSERVERS = ["adaptive", "do1", "do2", "none"]
TRIGGERS = ["every_step", "periodic", "article", "nath"]


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_combination_reproduces_simulate(controller):
    base = short(etsmc.load_scenario("exp1_case1"), 1.5)
    for observer, trigger in itertools.product(OBSERVERS, TRIGGERS):
        sc = base.replace(controller={"kind": controller}, observer={"kind": observer},
                          trigger={"kind": trigger, **({"period": 0.05} if trigger == "periodic"
                                                       else {})})
        assert_same(sc, closed_loop(sc))


@pytest.mark.parametrize("changes", [
    {"sensor": {"kind": "noisy", "noise_std": [0.01, 0.01, 0.005], "quantization":
                [0.001, 0.001, 0.001], "period": 0.03, "seed": 3}},
    {"actuator": {"kind": "limited", "v_max": 1.0, "omega_max": 1.5, "accel_max": 3.0,
                  "faults": [{"kind": "bias", "wheel": "left", "start": 1.0, "value": 0.5}]}},
    {"channel": {"loss": 0.3, "delay_steps": 2, "seed": 5}},
    {"plant": {"kind": "dynamic"}},
])
def test_sensor_actuator_channel_and_plant_stages_reproduce_simulate(changes):
    sc = short(etsmc.load_scenario("exp2_proposed_et"), 2.0).replace(**changes)
    assert_same(sc, closed_loop(sc))


def test_state_survives_json_mid_run():
    sc = short(etsmc.load_scenario("exp2_proposed_et").replace(
        **{"channel": {"loss": 0.2, "delay_steps": 1, "seed": 1}}), 1.0)
    straight = closed_loop(sc)

    def restart(k, tr):  # a robot that reboots every 97 steps and reloads its saved state
        if k % 97 == 0 and k > 0:
            fresh = Tracker.from_scenario(sc)
            fresh.restore(json.loads(json.dumps(tr.state())))
            return fresh
        return tr

    restarted = closed_loop(sc, on_step=restart)
    for name, a in straight.items():
        assert np.array_equal(a, restarted[name]), name


def test_reset_starts_again():
    sc = short(etsmc.load_scenario("exp1_case1"), 0.2)
    tr = Tracker.from_scenario(sc)
    first = closed_loop(sc, tracker=tr)
    tr.reset()
    assert tr.steps == 0
    again = closed_loop(sc, tracker=tr)
    assert np.array_equal(first["V_applied"], again["V_applied"])


def test_command_fields():
    tr = Tracker.from_scenario("exp1_case1")
    c = tr.step(0.0, (-1.0, -1.0, 0.0))
    assert isinstance(c, Command) and c.sent and c.warning is None and not c.lost
    v, omega, *_ = c
    assert (v, omega) == (c.v, c.omega) and all(math.isfinite(x) for x in (v, omega, *c.s))
    c = tr.step(0.05, (-1.0, -1.0, 0.0))  # five periods later
    assert "differs from dt" in c.warning


def _snapshot(tr):
    return json.dumps(tr.state())


@pytest.mark.parametrize("t, pose, ref, word", [
    (0.02, (0.0, math.nan, 0.0), None, "pose"),
    (0.02, (0.0, 0.0), None, "pose"),
    (0.02, np.zeros((3, 1)), None, "pose"),
    (0.02, "abc", None, "pose"),
    (0.0, (0.0, 0.0, 0.0), None, "t"),        # repeats the previous time
    (-0.01, (0.0, 0.0, 0.0), None, "t"),      # goes backwards
    (math.inf, (0.0, 0.0, 0.0), None, "t"),
    (0.02, (0.0, 0.0, 0.0), (1.0, 2.0), "ref"),
    (0.02, (0.0, 0.0, 0.0), (math.nan,) * 7, "ref"),
])
def test_bad_step_names_the_argument_and_changes_nothing(t, pose, ref, word):
    tr = Tracker.from_scenario("exp1_case1")
    tr.step(0.0, (-1.0, -1.0, 0.0))
    before = _snapshot(tr)
    with pytest.raises(ValueError, match=rf"^{word}: "):
        tr.step(t, pose, ref)
    assert _snapshot(tr) == before
    tr.step(0.01, (-1.0, -1.0, 0.0))  # and it still works


def test_restore_refuses_another_configuration_and_changes_nothing():
    a = Tracker.from_scenario("exp1_case1")
    b = Tracker.from_scenario(etsmc.load_scenario("exp1_case1").replace(
        **{"controller.switching_width": 0.1}))
    for tr in (a, b):
        tr.step(0.0, (-1.0, -1.0, 0.0))
    before = _snapshot(a)
    with pytest.raises(ValueError, match=r"^state: .*another configuration"):
        a.restore(b.state())
    bad = a.state()
    bad["observer"] = bad["observer"][:-1]
    with pytest.raises(ValueError, match=r"^state: observer"):
        a.restore(bad)
    with pytest.raises(ValueError, match=r"^state: not a tracker state"):
        a.restore({"k": 3})
    assert _snapshot(a) == before


def test_from_components_with_an_explicit_reference_row():
    sc = short(etsmc.load_scenario("exp1_case1"), 0.5)
    ref = build_loop(sc).ref
    tr = Tracker.from_components(sc.simulation.dt, surface=sc.surface, controller=sc.controller,
                                 observer=sc.observer)
    tr_sc = Tracker.from_scenario(sc)
    with pytest.raises(ValueError, match=r"^ref: "):
        tr.step(0.0, (-1.0, -1.0, 0.0))
    q = (-1.0, -1.0, 0.0)
    for k in range(len(ref)):
        a, b = tr.step(k * sc.simulation.dt, q, ref[k]), tr_sc.step(k * sc.simulation.dt, q)
        assert a == b
        q = (q[0] + 0.01 * a.v * math.cos(q[2]), q[1] + 0.01 * a.v * math.sin(q[2]),
             q[2] + 0.01 * a.omega)


def test_off_grid_time_samples_the_reference():
    sc = etsmc.load_scenario("exp1_case1")
    tr = Tracker.from_scenario(sc)
    tr.step(0.0, (-1.0, -1.0, 0.0))
    c = tr.step(0.0123, (-1.0, -1.0, 0.0))
    row = sc.reference.sample(np.array([0.0123]))[0]
    E = etsmc.plant.posture_error((-1.0, -1.0, 0.0), row)
    assert np.allclose(c.E, E, atol=1e-15, rtol=0)


def test_packet_round_trip():
    p = Packet(12, 0.024, (0.1, -0.2, 0.3), (0.01, 0.02), tuple(float(i) for i in range(7)))
    data = p.to_bytes()
    assert len(data) == PACKET_STRUCT.size == 112
    assert Packet.from_bytes(data) == p
    with pytest.raises(ValueError, match=r"^data: "):
        Packet.from_bytes(data[:-1])


@pytest.mark.parametrize("name, changes", [
    ("exp2_proposed_et", {}),
    ("exp2_nath", {}),
    ("exp1_case1", {"actuator": {"kind": "limited", "v_max": 1.0, "omega_max": 1.0,
                                 "observer_sees": "commanded"}}),
    ("exp1_case1", {"actuator": {"kind": "limited", "v_max": 1.0, "omega_max": 1.0,
                                 "faults": [{"kind": "bias", "wheel": "right", "value": 0.3}]}}),
    ("exp1_case2", {"sensor": {"kind": "noisy", "noise_std": [0.01, 0.01, 0.01], "seed": 2}}),
])
def test_split_matches_the_tracker(name, changes):
    sc = short(etsmc.load_scenario(name), 2.0).replace(**changes)
    reference = closed_loop(sc)
    lp = build_loop(sc)
    plant = plant_of(sc, lp)
    sensor, actuator = SensorSide(sc), ActuatorSide(sc)
    n = lp.n_steps + 1
    V, sent = np.zeros((n, 2)), np.zeros(n, bool)
    for k in range(n):
        t = k * lp.dt
        packet = sensor.measure(t, plant.pose())
        if packet is not None:
            actuator.receive(packet.to_bytes())  # through the wire format
        Va, Vo = actuator.actuate(t)
        sensor.commit(Vo)
        V[k], sent[k] = Va, packet is not None
        plant.step(k, Va)
    assert np.array_equal(sent, reference["event"])
    assert float(np.max(np.abs(V - reference["V_applied"]))) <= TOL


def test_split_refuses_a_simulated_channel():
    sc = etsmc.load_scenario("exp1_case1").replace(**{"channel.delay_steps": 1})
    with pytest.raises(ValueError, match=r"^scenario: "):
        SensorSide(sc)


def test_state_vector_round_trip_mid_run():
    sc = short(etsmc.load_scenario("exp1_case1").replace(
        **{"channel": {"delay_steps": 2}, "trigger": {"kind": "periodic", "period": 0.03}}), 0.6)
    straight = closed_loop(sc)
    size = len(Tracker.from_scenario(sc).state_vector())

    def restart(k, tr):
        if k % 13 == 0:
            v = tr.state_vector()
            assert v.shape == (size,)
            fresh = Tracker.from_scenario(sc)
            fresh.restore_vector(v)
            return fresh
        return tr

    restarted = closed_loop(sc, on_step=restart)
    for name, a in straight.items():
        assert np.array_equal(a, restarted[name]), name
    with pytest.raises(ValueError, match=r"^vec: "):
        Tracker.from_scenario(sc).restore_vector(np.zeros(size + 1))
