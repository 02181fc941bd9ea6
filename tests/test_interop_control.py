"""python-control adapters (etsmc.interop.control): the interconnected controller and plant
reproduce etsmc.simulate; the continuous-time plant agrees with the engine's integrator."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

ct = pytest.importorskip("control")

import etsmc  # noqa: E402
from etsmc.interop.control import (  # noqa: E402
    CONTROLLER_OUTPUTS,
    POSE,
    closed_loop,
    controller,
    plant,
)


@pytest.mark.parametrize("name, changes", [
    ("exp1_case1", {}),
    ("exp2_proposed_et", {}),
    ("exp1_case1", {"plant": {"kind": "dynamic"}, "actuator": {"kind": "limited", "v_max": 1.5}}),
])
def test_closed_loop_reproduces_simulate(name, changes):
    sc = etsmc.load_scenario(name).replace(**{"simulation.duration": 1.5}, **changes)
    sys = closed_loop(sc)
    assert list(sys.input_labels) == ["d_1", "d_2"] and np.isfinite(sys.x0).all()
    r = ct.input_output_response(sys, sys.timepts, 0.0, sys.x0)
    res = etsmc.simulate(sc, checks=False)
    assert list(r.output_labels) == POSE + CONTROLLER_OUTPUTS
    assert float(np.max(np.abs(r.outputs[:3].T - res.q))) <= 1e-12
    assert float(np.max(np.abs(r.outputs[3:5].T - res.V_applied))) <= 1e-12
    assert np.array_equal(r.outputs[5] > 0.5, res.event)
    assert float(np.max(np.abs(r.outputs[8:10].T - res.d_hat))) <= 1e-12


def test_controller_is_a_pure_function_of_its_state():
    sc = etsmc.load_scenario("exp1_case1")
    sys = controller(sc)
    x0 = sys.x0
    u = np.array([-1.0, -1.0, 0.0])
    y1 = sys._out(0.0, x0, u)
    x1 = sys._rhs(0.0, x0, u)
    assert np.array_equal(sys._out(0.0, x0, u), y1)  # evaluating twice changes nothing
    assert np.array_equal(sys._rhs(0.0, x0, u), x1)
    assert not np.array_equal(x1, x0)


def test_continuous_plant_agrees_with_the_engine_within_integrator_tolerance():
    """Integrate the continuous-time plant (2.1)+(2.4) by python-control (scipy, rtol 1e-11)
    over each period from simulate's pose with simulate's held command: the next pose is
    simulate's to within RK4's local error."""
    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.5})
    res = etsmc.simulate(sc, checks=False)
    sys = plant(sc, continuous=True)
    dt = sc.simulation.dt
    worst = 0.0
    for k in range(0, len(res.t) - 1, 5):
        T = np.array([k * dt, (k + 1) * dt])
        U = np.repeat(res.V_applied[k][:, None], 2, axis=1)
        r = ct.input_output_response(sys, T, U, res.q[k],
                                     solve_ivp_kwargs={"rtol": 1e-11, "atol": 1e-12})
        worst = max(worst, float(np.max(np.abs(r.outputs[:, -1] - res.q[k + 1]))))
    assert worst < 1e-9


def test_mujoco_and_continuous_dynamic_plants_are_refused():
    sc = etsmc.load_scenario("exp1_case1")
    with pytest.raises(ValueError, match=r"^continuous: "):
        plant(sc.replace(plant={"kind": "dynamic"}), continuous=True)
    with pytest.raises(ValueError, match=r"^scenario: "):
        plant(etsmc.load_scenario("mujoco_circle"))


def test_systems_have_named_states_and_finite_initial_states():
    sc = etsmc.load_scenario("exp1_case1").replace(**{"channel.delay_steps": 1})
    ctrl = controller(sc)
    labels = list(ctrl.state_labels)
    assert labels[:4] == ["k", "t_prev", "V_1", "V_2"] and "t_last" in labels
    assert ["pend_v_0", "pend_omega_0", "pend_v_1", "pend_omega_1", "pend_flag_0",
            "pend_flag_1"] == [n for n in labels if n.startswith("pend")]
    assert [n for n in labels if n.startswith("observer_")] == [f"observer_{i}" for i in range(9)]
    assert len(labels) == len(set(labels)) == ctrl.nstates
    assert np.array_equal(ctrl.x0, np.zeros(ctrl.nstates))  # a tracker before its first step
    dyn = plant(sc.replace(plant={"kind": "dynamic"}))
    assert list(dyn.state_labels) == ["x", "y", "theta", "v_body", "omega_body"]
    assert np.array_equal(dyn.x0, [*sc.robot.initial_pose, 0.0, 0.0])
    assert list(plant(sc, disturbance_input=True).input_labels) == ["v", "omega", "d_1", "d_2"]


def test_a_constant_disturbance_input_is_the_scenario_with_that_constant_added():
    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 1.0})
    sys = closed_loop(sc)
    U = np.array([[0.05], [-0.02]]) * np.ones((2, len(sys.timepts)))
    r = ct.input_output_response(sys, sys.timepts, U, sys.x0)
    d = sc.disturbance
    shifted = sc.replace(**{"disturbance.d1.constant": d.d1.constant + 0.05,
                            "disturbance.d2.constant": d.d2.constant - 0.02})
    res = etsmc.simulate(shifted, checks=False)
    assert float(np.max(np.abs(r.outputs[:3].T - res.q))) <= 1e-9
    assert float(np.max(np.abs(r.outputs[:3].T - etsmc.simulate(sc, checks=False).q))) > 1e-4


def test_the_old_tuple_returns_still_unpack_with_a_deprecation_warning():
    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.2})
    with pytest.warns(DeprecationWarning, match=r"unpacking 'sys, x0 = \.\.\.' is deprecated"):
        sys, x0 = controller(sc)
    assert np.array_equal(x0, sys.x0)
    with pytest.warns(DeprecationWarning):
        sys, x0 = plant(sc)
    assert np.array_equal(x0, sc.robot.initial_pose)
    with pytest.warns(DeprecationWarning, match=r"closed_loop"):
        sys, x0, T = closed_loop(sc)
    r = ct.input_output_response(sys, T, 0.0, x0)
    assert float(np.max(np.abs(r.outputs[:3].T - etsmc.simulate(sc, checks=False).q))) <= 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the system itself, used as a system: no warning
        ct.input_output_response(closed_loop(sc), T, 0.0, closed_loop(sc).x0)


@pytest.mark.parametrize("call, message", [
    (lambda p, c: p.dynamics(0.0, p.x0, [np.nan, 0.0]), r"^u: non-finite value nan at index 0 \(v\)"),
    (lambda p, c: p.dynamics(0.0, p.x0, [1.0]), r"^u: expected shape \(2,\), got shape \(1,\)$"),
    (lambda p, c: p.output(0.0, [0.0, np.inf, 0.0], [0.0, 0.0]), r"^x: non-finite value inf"),
    (lambda p, c: p.dynamics(np.nan, p.x0, [0.0, 0.0]), r"^t: expected a finite number \(s\)"),
    (lambda p, c: c.output(0.0, c.x0, [1.0, 2.0]), r"^u: expected shape \(3,\), got shape \(2,\)$"),
    (lambda p, c: c.dynamics(0.0, c.x0, [0.0, 0.0, np.nan]), r"^u: non-finite value nan at index 2"),
    (lambda p, c: c.dynamics(0.0, np.r_[np.nan, c.x0[1:]], [0.0, 0.0, 0.0]),
     r"^x: k \(element 0\) must be an integer"),
])
def test_inputs_and_states_are_checked_in_one_line(call, message):
    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.2})
    with pytest.raises(ValueError, match=message):
        call(plant(sc), controller(sc))
