"""python-control adapters: the controller and the plant as ``control.nlsys`` systems.

``pip install 'etsmc[control]'`` (python-control >= 0.10). Three systems, every signal and state
named, each carrying its (finite) initial state as ``sys.x0``:

- :func:`controller` (discrete time, period ``simulation.dt``): inputs the measured pose
  ``x, y, theta``; outputs the applied command ``v, omega`` and ``sent`` (1 on an event),
  ``s1, s2`` (sliding variable), ``d_hat1, d_hat2`` (disturbance estimate). Its state is
  :meth:`etsmc.online.Tracker.state_vector`, its state names
  :meth:`etsmc.online.Tracker.state_labels` (``k``, ``t_prev``, the loop memory ``V_1 ...
  t_last``, the delay line, then ``observer_0``, ... per component); it is advanced by
  :meth:`etsmc.online.Tracker.step`, i.e. by :func:`etsmc.engine.control_step`. Its initial
  state is all zeros (a tracker before its first measurement), python-control's default;
- :func:`plant` (discrete time, the same period): inputs ``v, omega`` held over the period (and,
  with ``disturbance_input=True``, ``d_1, d_2``: a matched disturbance held over the period and
  added to the scenario's (2.4)); outputs the pose; states the pose, then the body velocities
  ``v_body, omega_body`` of the dynamic plant; one step of the scenario's plant kernel (kinematic
  (2.1) or dynamic, with the disturbance (2.4) at the integrator's stage times), exactly as
  :func:`etsmc.engine.run_loop` steps it;
- :func:`plant` with ``continuous=True``: the kinematics (2.1) with the disturbance of (2.4) as
  a continuous-time system, for python-control's own integrators (python-control connects only
  systems of one timebase, so this one is for open-loop use or a continuous controller).

:func:`closed_loop` connects the first two by signal name, with the disturbance ``d_1, d_2`` as
its inputs; ``control.input_output_response(sys, sys.timepts, 0.0, sys.x0)`` then reproduces
:func:`etsmc.simulate` (``tests/test_interop_control.py``).

Inputs and states are checked at every evaluation (:mod:`etsmc.arguments`): an input that is not
finite or of the wrong length raises ``ValueError`` naming ``u``, a bad state names ``x``, a
time outside the scenario's horizon names ``t``.

Until etsmc 0.1.0 these functions returned tuples (``sys, x0 = controller(sc)``, ``sys, x0, T =
closed_loop(sc)``); unpacking the returned system that way still works for one more release,
with a ``DeprecationWarning``.
"""

from __future__ import annotations

import warnings

import numpy as np

try:
    import control as ct
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError("etsmc.interop.control needs python-control: "
                      "pip install 'etsmc[control]'") from exc

from etsmc import arguments
from etsmc.dispatch import KC
from etsmc.engine import disturbance_table, drivers
from etsmc.online import Tracker
from etsmc.simulate import build_loop, n_steps

POSE = ["x", "y", "theta"]
COMMAND = ["v", "omega"]
DISTURBANCE = ["d_1", "d_2"]
CONTROLLER_OUTPUTS = [*COMMAND, "sent", "s1", "s2", "d_hat1", "d_hat2"]


def _unpacked(sys, parts: tuple, old: str):
    warnings.warn(f"unpacking '{old}' is deprecated: the function returns the system itself, "
                  "with its initial state as sys.x0 (and closed_loop's time grid as "
                  "sys.timepts); this form will be removed in the next release",
                  DeprecationWarning, stacklevel=3)
    return iter(parts)


class System(ct.NonlinearIOSystem):
    """A ``control.nlsys`` that carries its initial state ``x0`` (a finite ``float64`` vector)."""

    x0: np.ndarray

    def __iter__(self):
        # etsmc 0.1.0 returned (system, x0): python-control's own idiom for a changed return
        # value (its OperatingPoint) is this, unpacking kept for a while
        return _unpacked(self, (self, self.x0), "sys, x0 = ...")


class ClosedLoop(ct.InterconnectedSystem):
    """The interconnected controller and plant, with its initial state ``x0`` and the
    scenario's time grid ``timepts`` (``k dt``, ``k = 0 .. n``)."""

    x0: np.ndarray
    timepts: np.ndarray

    def __iter__(self):
        return _unpacked(self, (self, self.x0, self.timepts), "sys, x0, T = closed_loop(...)")


def _system(update, output, x0, **kwargs) -> System:
    sys = System(update, output, **kwargs)
    sys.x0 = np.asarray(x0, dtype=np.float64)
    return sys


def _time(t, lp) -> int:
    """The step index of time ``t`` on the scenario's grid, checked (a one-line error naming
    ``t``)."""
    t = arguments.number(t, "t", unit="s")
    k = int(round(t / lp.dt))
    if not 0 <= k <= lp.n_steps:
        raise arguments.ArgumentError(f"t: {t:.6g} s is outside the scenario's horizon "
                                      f"[0, {lp.n_steps * lp.dt:g}] s")
    return k


def controller(scenario, name: str = "etsmc_controller") -> System:
    """The scenario's controller with its observer, trigger and hold as a discrete-time
    ``control.nlsys`` (module docstring); ``sys.x0`` is its initial state (zeros).

    Each evaluation restores the tracker from the state vector first, so the system's update and
    output functions are pure functions of ``(t, x, u)``, as python-control requires.
    """
    sc = arguments.scenario(scenario)
    tracker = Tracker.from_scenario(sc)

    def _step(t, x, u):
        u = arguments.vector(u, len(POSE), "u", labels=POSE)
        t = arguments.number(t, "t", unit="s")
        tracker.restore_vector(x, name="x")
        return tracker.step(t, u)

    def update(t, x, u, params):
        _step(t, x, u)
        return tracker.state_vector()

    def output(t, x, u, params):
        c = _step(t, x, u)
        return np.array([c.v, c.omega, float(c.sent), *c.s, *c.d_hat])

    fresh = Tracker.from_scenario(sc)
    return _system(update, output, fresh.state_vector(), inputs=POSE,
                   outputs=CONTROLLER_OUTPUTS, states=fresh.state_labels(), dt=sc.simulation.dt,
                   name=name)


def plant(scenario, continuous: bool = False, name: str = "etsmc_plant",
          disturbance_input: bool = False) -> System:
    """The scenario's plant as a ``control.nlsys`` (module docstring); ``sys.x0`` is its
    initial state (the scenario's initial pose, and velocity for the dynamic plant).

    Discrete time by default: one step of the plant kernel over the period with the input held.
    With ``continuous``, the kinematic plant (2.1) with the disturbance of (2.4) in continuous
    time. With ``disturbance_input``, two more inputs ``d_1, d_2`` (m/s, rad/s) add a matched
    disturbance to the scenario's, held over the period (discrete) or as given (continuous).
    """
    sc = arguments.scenario(scenario)
    continuous = arguments.flag(continuous, "continuous")
    disturbance_input = arguments.flag(disturbance_input, "disturbance_input")
    if getattr(sc.plant, "stepped", False):
        raise ValueError(f"scenario: plant.kind = {sc.plant.kind!r} is stepped from Python; use "
                         "etsmc.online.Tracker with its plant instead")
    lp = build_loop(sc)
    x0 = lp.plant_state()
    states = list(getattr(sc.plant, "state_names", ())) or POSE + [
        f"p{i}" for i in range(3, len(x0))]
    inputs = COMMAND + (DISTURBANCE if disturbance_input else [])

    def checked(x, u):
        return (np.array(arguments.vector(x, len(x0), "x", labels=states)),
                arguments.vector(u, len(inputs), "u", labels=inputs))

    def pose(t, x, u, params):
        if continuous:
            arguments.number(t, "t", unit="s")
        else:
            _time(t, lp)
        return checked(x, u)[0][:3]

    if continuous:
        if getattr(sc.plant, "continuous_rate", None) is None:
            raise ValueError("continuous: only a plant with a continuous-time form (the "
                             f"kinematic plant (2.1)) has one here, the scenario's is "
                             f"{sc.plant.kind!r}")
        signal = lp.disturbance

        def rate(t, x, u, params):
            x, u = checked(x, u)
            d = signal.values(np.array([arguments.number(t, "t", unit="s")]))[0]
            if disturbance_input:
                d = d + np.asarray(u[2:4])
            return np.array(sc.plant.continuous_rate((x[0], x[1], x[2]), (u[0], u[1]),
                                                      (d[0], d[1])))

        return _system(rate, pose, x0, inputs=inputs, outputs=POSE, states=states, name=name)
    dist, code = disturbance_table(lp), int(lp.kernel_codes()[KC.plant_step])
    plant_step = drivers(*lp.components()).plant_step
    scratch = np.empty((len(lp.tableau.b), 5))

    def update(t, x, u, params):
        k = _time(t, lp)
        xn, u = checked(x, u)
        table, row = dist, k
        if disturbance_input:  # this step's stage values of (2.4), plus the input, held
            table, row = dist[:, k:k + 1, :] + np.array(u[2:4])[:, None, None], 0
        plant_step(code, lp.plant_p, xn, (u[0], u[1]), lp.dt, lp.tableau.a, lp.tableau.b,
                   table, row, scratch)
        return xn

    return _system(update, pose, x0, inputs=inputs, outputs=POSE, states=states, dt=lp.dt,
                   name=name)


def closed_loop(scenario, name: str = "etsmc_loop") -> ClosedLoop:
    """:func:`controller` and the discrete :func:`plant` (with ``disturbance_input``) connected
    by signal name: inputs ``d_1, d_2`` (a matched disturbance added to the scenario's; 0
    reproduces :func:`etsmc.simulate`), outputs the pose then the controller's outputs;
    ``sys.x0`` its initial state, ``sys.timepts`` the scenario's time grid ``k dt``."""
    sc = arguments.scenario(scenario)
    ctrl = controller(sc)
    pl = plant(sc, disturbance_input=True)
    sys = ct.interconnect([ctrl, pl], inplist=DISTURBANCE, inputs=DISTURBANCE,
                          outlist=POSE + CONTROLLER_OUTPUTS, outputs=POSE + CONTROLLER_OUTPUTS,
                          name=name)
    # interconnect builds an InterconnectedSystem; ClosedLoop only adds x0, timepts and the old
    # unpacking, so the object is given that class rather than built a second time
    sys.__class__ = ClosedLoop
    sys.x0 = np.concatenate([ctrl.x0, pl.x0])
    sys.timepts = np.arange(n_steps(sc) + 1) * sc.simulation.dt
    return sys
