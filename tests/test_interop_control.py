"""python-control adapters (etsmc.interop.control): the interconnected controller and plant
reproduce etsmc.simulate; the continuous-time plant agrees with the engine's integrator."""

from __future__ import annotations

import numpy as np
import pytest

ct = pytest.importorskip("control")

import etsmc  # noqa: E402
from etsmc.interop.control import CONTROLLER_OUTPUTS, POSE, closed_loop, controller, plant  # noqa: E402


@pytest.mark.parametrize("name, changes", [
    ("exp1_case1", {}),
    ("exp2_proposed_et", {}),
    ("exp1_case1", {"plant": {"kind": "dynamic"}, "actuator": {"kind": "limited", "v_max": 1.5}}),
])
def test_closed_loop_reproduces_simulate(name, changes):
    sc = etsmc.load_scenario(name).replace(**{"simulation.duration": 1.5}, **changes)
    sys, x0, T = closed_loop(sc)
    r = ct.input_output_response(sys, T, 0.0, x0)
    res = etsmc.simulate(sc, checks=False)
    assert list(r.output_labels) == POSE + CONTROLLER_OUTPUTS
    assert float(np.max(np.abs(r.outputs[:3].T - res.q))) <= 1e-12
    assert float(np.max(np.abs(r.outputs[3:5].T - res.V_applied))) <= 1e-12
    assert np.array_equal(r.outputs[5] > 0.5, res.event)
    assert float(np.max(np.abs(r.outputs[8:10].T - res.d_hat))) <= 1e-12


def test_controller_is_a_pure_function_of_its_state():
    sc = etsmc.load_scenario("exp1_case1")
    sys, x0 = controller(sc)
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
    sys, _ = plant(sc, continuous=True)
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
