"""From a scenario to a result: build the packed loop and run the engine."""

from __future__ import annotations

import numpy as np

from etsmc.config import Scenario
from etsmc.engine import Loop, run, run_stepped
from etsmc.integrators import INTEGRATORS
from etsmc.plant import posture_error
from etsmc.result import STATUS_DEGRADED, STATUS_OK, Result


def reference_of(scenario: Scenario):
    """The scenario's reference (any kind of :mod:`etsmc.references`: ``sample(t)`` gives the
    ``(len(t), 7)`` array of :data:`etsmc.reference.REF_COLUMNS`)."""
    return scenario.reference


def n_steps(scenario: Scenario) -> int:
    """Number of steps ``round(duration / dt)``."""
    sim = scenario.simulation
    return max(1, int(round(sim.duration / sim.dt)))


def build_loop(scenario: Scenario, reference: np.ndarray | None = None) -> Loop:
    """Pack every component of ``scenario`` for :func:`etsmc.engine.run`.

    ``reference`` reuses an already sampled reference (same reference and grid), as Monte Carlo
    studies do.
    """
    sim = scenario.simulation
    n = n_steps(scenario)
    if reference is None:
        reference = reference_of(scenario).sample(np.arange(n + 1) * sim.dt)
    ref = reference
    q0 = np.array(scenario.robot.initial_pose, dtype=float)
    E0 = np.array(posture_error(tuple(q0), ref[0]))
    surf = scenario.surface
    ctrl, obs, trig = scenario.controller, scenario.observer, scenario.trigger
    sen, act, plant = scenario.sensor, scenario.actuator, scenario.plant
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)
    plant_p, plant_x0 = np.zeros(0), None
    if plant.kind != "mujoco":  # MuJoCo's plant is built by its driver (simulate_stepped)
        free = act.free_wheels() if hasattr(act, "free_wheels") else None
        plant_p = plant.pack(free) if free is not None and plant.kind == "dynamic" else plant.pack()
        plant_x0 = f64(plant.initial_state(q0, scenario.robot.initial_velocity))
    return Loop(dt=sim.dt, n_steps=n, q0=q0, ref=ref, disturbance=scenario.disturbance.signal(),
                tableau=INTEGRATORS[sim.integrator],
                controller=ctrl, controller_p=f64(ctrl.pack(surf)),
                controller_x0=f64(ctrl.initial_state(surf, E0, ref[0])),
                observer=obs, observer_p=f64(obs.pack(surf)),
                observer_z0=f64(obs.initial_state(surf, E0, ref[0])),
                trigger=trig, trigger_p=f64(trig.pack(sim.dt, surf)),
                trigger_w0=f64(trig.initial_state()),
                max_error=sim.max_error, delay=scenario.channel.delay_steps,
                lost=lost_mask(scenario, n + 1),
                sensor=sen, sensor_p=f64(sen.pack(sim.dt)), sensor_w0=f64(sen.initial_state(q0)),
                noise=f64(sen.noise_table(n + 1)),
                actuator=act, actuator_p=f64(act.pack(sim.dt)),
                actuator_w0=f64(act.initial_state()),
                plant=plant, plant_p=f64(plant_p), plant_x0=plant_x0)


def lost_mask(scenario: Scenario, n: int) -> np.ndarray:
    """Which of the ``n`` instants would lose a sample sent then (seeded, reproducible)."""
    ch = scenario.channel
    if ch.loss == 0.0:
        return np.zeros(n, dtype=np.bool_)
    return np.random.default_rng(ch.seed).random(n) < ch.loss


def simulate(scenario: Scenario, engine: str = "compiled", checks: bool = True) -> Result:
    """Simulate ``scenario``; the result carries the full configuration.

    ``engine="compiled"`` (default; falls back to the reference engine when numba is absent or
    disabled) or ``"reference"`` (the same loop, run by Python). A MuJoCo plant
    (``[plant] kind = "mujoco"``) is always stepped from Python (:func:`etsmc.engine.run_stepped`).

    With ``checks`` (the default) the theory checks guard the run (:func:`etsmc.checks.guard`):
    each violated condition is a :class:`etsmc.checks.CheckWarning`, and under
    ``simulation.on_violation = "error"`` a :class:`etsmc.checks.CheckError` is raised before
    anything runs. After the run :func:`etsmc.checks.diagnose` judges it: a run that finished but
    whose tracking or observer broke down gets status ``"degraded"`` and a message. Both are
    recorded in ``Result.diagnostics``.
    """
    from etsmc import checks as _checks

    report = _checks.guard(scenario) if checks else None
    loop = build_loop(scenario)
    config = scenario.model_dump(mode="json")
    if scenario.plant.kind == "mujoco":
        from etsmc.plants.mujoco import MujocoPlant

        result = run_stepped(loop, MujocoPlant.from_spec(scenario.plant, scenario.simulation.dt),
                             config=config, velocity=scenario.robot.initial_velocity)
    else:
        result = run(loop, config=config, engine=engine)
    if report is not None:
        attach_diagnostics(scenario, result, report)
    return result


def attach_diagnostics(scenario: Scenario, result: Result, report) -> None:
    """Record ``report``'s violations and :func:`etsmc.checks.diagnose`'s findings in
    ``result.diagnostics``; a finished run with a degrading finding becomes ``"degraded"``."""
    from etsmc import checks as _checks

    found = _checks.diagnose(scenario, result, report)
    result.diagnostics = {
        "violated": [{"key": r.key, "equation": r.equation, "warning": r.warning()}
                     for r in report.violated],
        "run": [{"key": d.key, "message": d.message, "degrades": d.degrades} for d in found]}
    bad = [d.message for d in found if d.degrades]
    if bad and result.status == STATUS_OK:
        result.status = STATUS_DEGRADED
        result.message = "; ".join(bad)
