"""From a scenario to a result: build the packed loop and run the engine."""

from __future__ import annotations

import numpy as np

from etsmc.config import Scenario
from etsmc.engine import Loop, run
from etsmc.integrators import INTEGRATORS
from etsmc.plant import posture_error
from etsmc.reference import Reference
from etsmc.result import Result
from etsmc.signals import Signal


def reference_of(scenario: Scenario) -> Reference:
    """The scenario's reference generator."""
    spec = scenario.reference
    return Reference(np.array(spec.initial_pose, dtype=float),
                     Signal.from_channels([spec.v.channel()]),
                     Signal.from_channels([spec.omega.channel()]))


def n_steps(scenario: Scenario) -> int:
    """Number of steps ``round(duration / dt)``."""
    sim = scenario.simulation
    return max(1, int(round(sim.duration / sim.dt)))


def build_loop(scenario: Scenario) -> Loop:
    """Pack every component of ``scenario`` for :func:`etsmc.engine.run`."""
    sim = scenario.simulation
    n = n_steps(scenario)
    t = np.arange(n + 1) * sim.dt
    ref = reference_of(scenario).sample(t)
    q0 = np.array(scenario.robot.initial_pose, dtype=float)
    E0 = np.array(posture_error(tuple(q0), ref[0]))
    surf = scenario.surface
    ctrl, obs, trig = scenario.controller, scenario.observer, scenario.trigger
    return Loop(dt=sim.dt, n_steps=n, q0=q0, ref=ref, disturbance=scenario.disturbance.signal(),
                tableau=INTEGRATORS[sim.integrator],
                controller=ctrl, controller_p=ctrl.pack(surf),
                controller_x0=ctrl.initial_state(surf, E0, ref[0]),
                observer=obs, observer_p=obs.pack(surf),
                observer_z0=obs.initial_state(surf, E0, ref[0]),
                trigger=trig, trigger_p=trig.pack(sim.dt), trigger_w0=trig.initial_state(),
                max_error=sim.max_error)


def simulate(scenario: Scenario, engine: str = "compiled") -> Result:
    """Simulate ``scenario``; the result carries the full configuration.

    ``engine="compiled"`` (default; falls back to the reference engine when numba is absent or
    disabled) or ``"reference"`` (the same loop and kernels, driven from Python).
    """
    return run(build_loop(scenario), config=scenario.model_dump(mode="json"), engine=engine)
