"""python-control adapters: the controller and the plant as ``control.nlsys`` systems.

``pip install 'etsmc[control]'`` (python-control >= 0.10). Three systems, named signals:

- :func:`controller` (discrete time, period ``simulation.dt``): inputs the measured pose
  ``x, y, theta``; outputs the applied command ``v, omega`` and ``sent`` (1 on an event),
  ``s1, s2`` (sliding variable), ``d_hat1, d_hat2`` (disturbance estimate). Its state is
  :meth:`etsmc.online.Tracker.state_vector`: the observer, the trigger, the hold and the delay
  line of the scenario, advanced by :meth:`etsmc.online.Tracker.step`, i.e. by
  :func:`etsmc.engine.control_step`;
- :func:`plant` (discrete time, the same period): inputs ``v, omega`` held over the period;
  outputs the pose; one step of the scenario's plant kernel (kinematic (2.1) or dynamic, with the
  disturbance (2.4) at the integrator's stage times), exactly as :func:`etsmc.engine.run_loop`
  steps it;
- :func:`plant` with ``continuous=True``: the kinematics (2.1) with the disturbance of (2.4) as
  a continuous-time system, for python-control's own integrators (python-control connects only
  systems of one timebase, so this one is for open-loop use or a continuous controller).

:func:`closed_loop` connects the first two; ``control.input_output_response(sys, T,
initial_state=x0)`` on ``T = k dt`` then reproduces :func:`etsmc.simulate`
(``tests/test_interop_control.py``).
"""

from __future__ import annotations

import numpy as np

try:
    import control as ct
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError("etsmc.interop.control needs python-control: "
                      "pip install 'etsmc[control]'") from exc

from etsmc.dispatch import plant_step
from etsmc.engine import disturbance_table
from etsmc.online import Tracker
from etsmc.plant import kinematics
from etsmc.simulate import build_loop

POSE = ["x", "y", "theta"]
COMMAND = ["v", "omega"]
CONTROLLER_OUTPUTS = [*COMMAND, "sent", "s1", "s2", "d_hat1", "d_hat2"]


def _scenario(scenario):
    if hasattr(scenario, "simulation"):
        return scenario
    from etsmc.config import load_scenario

    return load_scenario(scenario)


def controller(scenario, name: str = "etsmc_controller"):
    """The scenario's controller with its observer, trigger and hold as a discrete-time
    ``control.nlsys``; returns ``(system, x0)`` with ``x0`` its initial state.

    Each evaluation restores the tracker from the state vector first, so the system's update and
    output functions are pure functions of ``(t, x, u)``, as python-control requires.
    """
    sc = _scenario(scenario)
    tracker = Tracker.from_scenario(sc)

    def _step(t, x, u):
        tracker.restore_vector(x)
        return tracker.step(t, (float(u[0]), float(u[1]), float(u[2])))

    def update(t, x, u, params):
        _step(t, x, u)
        return tracker.state_vector()

    def output(t, x, u, params):
        c = _step(t, x, u)
        return np.array([c.v, c.omega, float(c.sent), *c.s, *c.d_hat])

    x0 = Tracker.from_scenario(sc).state_vector()
    states = [f"c{i}" for i in range(len(x0))]
    sys = ct.nlsys(update, output, inputs=POSE, outputs=CONTROLLER_OUTPUTS, states=states,
                   dt=sc.simulation.dt, name=name)
    return sys, x0


def plant(scenario, continuous: bool = False, name: str = "etsmc_plant"):
    """The scenario's plant as a ``control.nlsys``; returns ``(system, x0)``.

    Discrete time by default: one step of the plant kernel over the period with the input held
    (the plant state: the pose first, then any velocities of the dynamic plant). With
    ``continuous``, the kinematic plant (2.1) with the disturbance of (2.4) in continuous time.
    """
    sc = _scenario(scenario)
    lp = build_loop(sc)
    if sc.plant.kind == "mujoco":
        raise ValueError("scenario: plant.kind = 'mujoco' is stepped by MuJoCo; use "
                         "etsmc.online.Tracker with etsmc.plants.mujoco.MujocoPlant instead")
    x0 = lp.plant_state()
    states = POSE + [f"p{i}" for i in range(3, len(x0))]
    if continuous:
        if sc.plant.kind != "kinematic":
            raise ValueError("continuous: only the kinematic plant (2.1) has a continuous-time "
                             f"form here, the scenario's is {sc.plant.kind!r}")
        signal = lp.disturbance

        def rate(t, x, u, params):
            d = signal.values(np.array([float(t)]))[0]
            return np.array(kinematics((x[0], x[1], x[2]), (u[0], u[1]), (d[0], d[1])))

        sys = ct.nlsys(rate, lambda t, x, u, params: x[:3], inputs=COMMAND, outputs=POSE,
                       states=states, name=name)
        return sys, x0
    dist, code = disturbance_table(lp), int(lp.kernel_codes()[7])
    scratch = np.empty((len(lp.tableau.b), 5))
    dt, n = lp.dt, lp.n_steps

    def update(t, x, u, params):
        k = int(round(t / dt))
        if not 0 <= k <= n:
            raise ValueError(f"t: {t:.6g} s is outside the scenario's horizon [0, {n * dt:g}] s")
        xn = np.array(x, dtype=np.float64)
        plant_step(code, lp.plant_p, xn, (float(u[0]), float(u[1])), dt, lp.tableau.a,
                   lp.tableau.b, dist, k, scratch)
        return xn

    sys = ct.nlsys(update, lambda t, x, u, params: np.asarray(x)[:3], inputs=COMMAND,
                   outputs=POSE, states=states, dt=dt, name=name)
    return sys, x0


def closed_loop(scenario, name: str = "etsmc_loop"):
    """:func:`controller` and the discrete :func:`plant` connected by signal name; returns
    ``(system, x0, T)``: the system (no inputs; outputs the pose, then the controller's
    outputs), its initial state and the scenario's time grid ``T = k dt``."""
    sc = _scenario(scenario)
    ctrl, xc = controller(sc)
    pl, xp = plant(sc)
    sys = ct.interconnect([ctrl, pl], inplist=[], outlist=POSE + CONTROLLER_OUTPUTS,
                          outputs=POSE + CONTROLLER_OUTPUTS, name=name)
    n = build_loop(sc).n_steps
    return sys, np.concatenate([xc, xp]), np.arange(n + 1) * sc.simulation.dt
