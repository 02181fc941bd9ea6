"""Stages right from the first step: acceleration limits at t = 0, the observer from the
measured pose, the applied command's energy, limits that hold under faults, one geometry."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import etsmc
from etsmc.actuators import LimitedActuator
from etsmc.actuators.limited import Fault
from etsmc.components.contract import Context
from etsmc.config import ScenarioError
from etsmc.metrics import run_metrics
from etsmc.simulate import build_loop

CTX = Context(dt=0.01, n_steps=1, surface=None)
"""A packing context (the step of 0.01 s; these components read nothing else)."""


def run(sc):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return etsmc.simulate(sc)


def test_acceleration_limit_acts_at_the_first_step():
    """A robot at rest is not handed the controller's first command (5.8 m/s in Experiment 1)
    at once: the applied v rises at accel_max from the initial velocity."""
    base = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 2.0})
    free = run(base)
    assert free.V[0, 0] > 5.0  # what the controller asks at t = 0
    sc = base.replace(actuator={"kind": "limited", "accel_max": 2.0, "alpha_max": 4.0})
    res = run(sc)
    dt = sc.simulation.dt
    assert res.V_applied[0, 0] == pytest.approx(2.0 * dt)  # from rest: 0 + accel_max dt
    rate = np.abs(np.diff(np.concatenate([[0.0], res.V_applied[:, 0]]))) / dt
    assert np.max(rate) <= 2.0 * (1 + 1e-9)  # every step, the first included
    moving = run(sc.replace(**{"robot.initial_velocity": [0.5, 0.0], "plant": {"kind": "dynamic"}}))
    assert moving.V_applied[0, 0] == pytest.approx(0.5 + 2.0 * dt)  # from the declared velocity


def test_observer_starts_from_the_measured_pose():
    """With a sensor, the observer's s_hat(0) is that of the first measurement (the pose plus
    its noise), not of the true pose the robot does not know."""
    sc = etsmc.load_scenario("exp1_case1").replace(**{
        "simulation.duration": 1.0, "sensor": {"kind": "noisy", "noise_std": [0.05, 0.05, 0.02]}})
    lp = build_loop(sc)
    exact = build_loop(sc.replace(sensor={"kind": "ideal"}))
    assert not np.array_equal(lp.observer_z0, exact.observer_z0)
    # the measured pose gives the ideal sensor's start at that pose
    q_meas = np.array(sc.robot.initial_pose) + np.array([0.05, 0.05, 0.02]) * lp.noise[0]
    at_measured = build_loop(sc.replace(**{"sensor": {"kind": "ideal"},
                                           "robot.initial_pose": q_meas.tolist()}))
    assert np.allclose(lp.observer_z0, at_measured.observer_z0, rtol=0, atol=1e-12)
    # the robot loop starts the same way, from the pose it is given at its first step
    tr = etsmc.Tracker.from_scenario(sc)
    states = tr.parts.initial_states(tuple(sc.robot.initial_pose), tuple(lp.ref[0]))
    assert np.allclose(states[2], lp.observer_z0, rtol=0, atol=1e-12)


def test_energy_of_the_commanded_and_the_applied_command():
    sc = etsmc.load_scenario("exp1_case1").replace(
        actuator={"kind": "limited", "wheel_speed_max": 20.0})
    m = run_metrics(run(sc), sc.metrics)
    assert m["energy_applied"] < m["energy"]  # the wheels could not give what was asked
    ideal = run_metrics(run(etsmc.load_scenario("exp1_case1")))
    assert ideal["energy_applied"] == ideal["energy"]


def test_the_wheel_speed_limit_holds_under_a_bias_fault():
    act = LimitedActuator(wheel_speed_max=20.0,
                          faults=(Fault(kind="bias", wheel="right", value=8.0),))
    p, w = act.pack(CTX), act.initial_state(CTX)
    from etsmc._kernel import python_function

    apply = python_function(act.apply)
    r, L = act.wheel_radius, act.track_width
    for V in ((0.99, 0.0), (5.0, 3.0), (-2.0, 1.0)):
        v, om = apply(p, w, 0.0, V, 0.01)
        wheels = ((v + om * L / 2) / r, (v - om * L / 2) / r)
        assert max(abs(x) for x in wheels) <= 20.0 * (1 + 1e-12), (V, wheels)
    # below the limit, the bias acts in full: 8 rad/s on the right wheel
    w = act.initial_state(CTX)
    v, om = apply(p, w, 0.0, (0.2, 0.0), 0.01)
    assert (v + om * L / 2) / r == pytest.approx(0.2 / r + 8.0)


def test_plant_and_actuator_geometry_must_agree():
    with pytest.raises(ScenarioError) as exc:
        etsmc.load_scenario("dynamic_limited").replace(**{"plant.wheel_radius": 0.06})
    msg = str(exc.value)
    assert "actuator.wheel_radius = 0.05" in msg and "plant.wheel_radius = 0.06" in msg
    assert "\n" not in msg
