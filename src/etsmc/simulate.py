"""From a scenario to a result: build the packed loop and run the engine."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from etsmc._kernel import python_function
from etsmc._memo import per_object
from etsmc.components.contract import Context
from etsmc.config import Scenario
from etsmc.engine import Loop, run, run_stepped
from etsmc.integrators import INTEGRATORS
from etsmc.plant import posture_error
from etsmc.randomness import generator
from etsmc.result import STATUS_DEGRADED, STATUS_OK, Result


def reference_of(scenario: Scenario):
    """The scenario's reference (any kind of :mod:`etsmc.references`: ``sample(t)`` gives the
    ``(len(t), 7)`` array of :data:`etsmc.reference.REF_COLUMNS`)."""
    return scenario.reference


def n_steps(scenario: Scenario) -> int:
    """Number of steps ``round(duration / dt)``."""
    sim = scenario.simulation
    return max(1, int(round(sim.duration / sim.dt)))


class _Parts:
    """What one scenario's packs are computed from: the :class:`~etsmc.components.contract.Context`
    every component's ``pack`` and ``initial_state`` read, built once per run."""

    def __init__(self, scenario: Scenario, n: int, ref: np.ndarray, seed: int) -> None:
        self.sc, self.n, self.ref, self.dt = scenario, n, ref, scenario.simulation.dt
        self.seed = seed

    @functools.cached_property
    def q0(self) -> np.ndarray:
        return np.array(self.sc.robot.initial_pose, dtype=float)

    @functools.cached_property
    def noise(self) -> np.ndarray:
        return _f64(self.sc.sensor.noise_table(self.n + 1, self.seed))

    @functools.cached_property
    def ctx(self) -> Context:
        """The context of the run's packing; its ``E0`` is the error the robot measures at
        ``t = 0`` (the sensor's first measurement, noise and quantisation included): what the
        observer and the controller start from."""
        sc = self.sc
        base = Context(dt=self.dt, n_steps=self.n, surface=sc.surface, q0=self.q0,
                       ref0=self.ref[0], velocity0=tuple(sc.robot.initial_velocity),
                       seed=self.seed, scenario=sc)
        qm = python_function(sc.sensor.measure)(_f64(sc.sensor.pack(base)),
                                                _f64(sc.sensor.initial_state(base)), 0,
                                                tuple(float(v) for v in self.q0),
                                                tuple(float(v) for v in self.noise[0]))
        return dataclasses.replace(base, E0=np.array(posture_error(tuple(qm), self.ref[0])))


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _plant_x0(p: _Parts) -> np.ndarray | None:
    """The plant's initial state; ``None`` for a plant stepped from Python (its driver builds
    it)."""
    if getattr(p.sc.plant, "stepped", False):
        return None
    return _f64(p.sc.plant.initial_state(p.ctx))


_ROLE_FIELDS = {"controller": ("controller", "controller_p", "controller_x0"),
                "observer": ("observer", "observer_p", "observer_z0"),
                "trigger": ("trigger", "trigger_p", "trigger_w0"),
                "sensor": ("sensor", "sensor_p", "sensor_w0"),
                "actuator": ("actuator", "actuator_p", "actuator_w0"),
                "plant": ("plant", "plant_p", "plant_x0")}
"""The fields of :class:`etsmc.engine.Loop` of each component role: the record, its packed
parameters, its initial memory."""
_CONTEXT = ("simulation", "robot", "surface", "sensor", "seed")
"""What :attr:`_Parts.ctx` is computed from (``"seed"``: the run's seed)."""


def _component(role: str, state: str):
    """How :func:`build_loop` packs a role's parameters (``state`` false) or its initial memory
    (true), by the one contract of :mod:`etsmc.components.contract`."""
    from etsmc.components.contract import packed

    return lambda p: packed(getattr(p.sc, role), p.ctx, state)


_PACKS = {  # field of Loop: (the sections it is computed from, how)
    "q0": (("robot",), lambda p: p.q0),
    "disturbance": (("disturbance",), lambda p: p.sc.disturbance.signal()),
    **{fields[0]: ((role,), lambda p, r=role: getattr(p.sc, r)) for role, fields in
       _ROLE_FIELDS.items()},
    "controller_p": (("controller", "surface"), _component("controller", False)),
    "controller_x0": (("controller", *_CONTEXT), _component("controller", True)),
    "observer_p": (("observer", "surface"), _component("observer", False)),
    "observer_z0": (("observer", *_CONTEXT), _component("observer", True)),
    "trigger_p": (("trigger", "surface"), _component("trigger", False)),
    "trigger_w0": (("trigger",), _component("trigger", True)),
    "delay": (("channel",), lambda p: p.sc.channel.delay_steps),
    "lost": (("channel", "seed"), lambda p: lost_mask(p.sc, p.n + 1, p.seed)),
    "sensor_p": (("sensor",), _component("sensor", False)),
    "sensor_w0": (("sensor", "robot"), _component("sensor", True)),
    "noise": (("sensor", "seed"), lambda p: p.noise),
    "actuator_p": (("actuator",), _component("actuator", False)),
    "actuator_w0": (("actuator", "robot"), _component("actuator", True)),
    "plant_p": (("plant", "actuator"), _component("plant", False)),
    "plant_x0": (("plant", "robot"), _plant_x0),
}
"""How :func:`build_loop` fills each field of :class:`etsmc.engine.Loop` but the grid's, and
from which sections (``"seed"``: the run's seed; a loop built ``like`` another repacks a field
only when one of its sections differs)."""
_PACKED = tuple(dict.fromkeys(s for sections, _ in _PACKS.values() for s in sections
                              if s != "seed"))
"""The sections :func:`build_loop` packs (besides the grid and the reference)."""


_TABLES: dict = {}
"""The reference table of each reference record on each grid, while the record lives
(:func:`etsmc._memo.per_object`: a frozen record samples to the same table, so a scenario run
again does not sample it again)."""


def reference_table(scenario: Scenario, n: int) -> np.ndarray:
    """The reference of ``scenario`` sampled at its ``n + 1`` instants (rows of
    :data:`etsmc.reference.REF`), computed once per reference record and grid. The engine only
    reads it; do not write into it."""
    dt = scenario.simulation.dt
    return per_object(_TABLES, scenario.reference, (dt, n),
                      lambda: reference_of(scenario).sample(np.arange(n + 1) * dt))


def build_loop(scenario: Scenario, reference: np.ndarray | None = None,
               like: tuple[Scenario, Loop] | None = None, seed: int | None = None) -> Loop:
    """Pack every component of ``scenario`` for :func:`etsmc.engine.run`.

    ``seed`` is the run's seed (:mod:`etsmc.randomness`; default ``simulation.seed``).
    ``reference`` reuses an already sampled reference (same reference and grid), as Monte Carlo
    studies do. ``like = (other, its_loop)`` reuses the packed arrays of ``its_loop`` for every
    field whose sections (:data:`_PACKS`) ``scenario`` shares with ``other`` (the very same
    section objects, as :meth:`etsmc.config.Scenario.with_sections` leaves them): a Monte Carlo
    run repacks only what its variations change. The reused arrays are shared, not copied.
    """
    sim = scenario.simulation
    n = n_steps(scenario)
    if reference is None:
        reference = reference_table(scenario, n)
    seed = sim.seed if seed is None else int(seed)
    parts = _Parts(scenario, n, reference, seed)
    other, prev = like if like is not None else (None, None)
    if prev is not None and (scenario.simulation is other.simulation
                             and scenario.reference is other.reference
                             and _shipped_only(scenario)):
        differ = {s for s in _PACKED if getattr(scenario, s) is not getattr(other, s)}
        if seed != prev.seed:
            differ.add("seed")
        return dataclasses.replace(prev, ref=reference, seed=seed, **{
            name: make(parts) for name, (sections, make) in _PACKS.items()
            if not differ.isdisjoint(sections)})
    return Loop(dt=sim.dt, n_steps=n, ref=reference, tableau=INTEGRATORS[sim.integrator],
                max_error=sim.max_error, seed=seed,
                **{name: make(parts) for name, (_, make) in _PACKS.items()})


def _shipped_only(scenario: Scenario) -> bool:
    """Whether every component of ``scenario`` is a shipped one, whose packing reads only the
    sections :data:`_PACKS` names (a plug-in's may read any part of the context: it is always
    packed anew)."""
    return all(type(getattr(scenario, role)).__module__.startswith("etsmc.")
               for role in _ROLE_FIELDS)


def lost_mask(scenario: Scenario, n: int, seed: int | None = None) -> np.ndarray:
    """Which of the ``n`` instants would lose a sample sent then, in a run of seed ``seed``
    (default ``simulation.seed``): stream ``channel`` of :mod:`etsmc.randomness`."""
    ch = scenario.channel
    if not ch.random:
        return np.zeros(n, dtype=np.bool_)
    seed = scenario.simulation.seed if seed is None else seed
    return generator(seed, "channel", ch.seed).random(n) < ch.loss


def simulate(scenario: Scenario | str, engine: str = "compiled", checks: bool = True) -> Result:
    """Simulate ``scenario`` (a :class:`etsmc.Scenario`, or the name or path of one); the result
    carries the full configuration. Bad arguments raise ``ValueError``, one line naming them
    (:mod:`etsmc.arguments`).

    ``engine="compiled"`` (default; falls back to the reference engine when numba is absent or
    disabled) or ``"reference"`` (the same loop, run by Python). A plant stepped from Python
    (``stepped``: MuJoCo's) always is (:func:`etsmc.engine.run_stepped`).

    With ``checks`` (the default) the theory checks guard the run (:func:`etsmc.checks.guard`):
    each violated condition is a :class:`etsmc.checks.CheckWarning`, and under
    ``simulation.on_violation = "error"`` a :class:`etsmc.checks.CheckError` is raised before
    anything runs. After the run :func:`etsmc.checks.diagnose` judges it: a run that finished but
    whose tracking or observer broke down gets status ``"degraded"`` and a message. Both are
    recorded in ``Result.diagnostics``.
    """
    from etsmc import arguments
    from etsmc import checks as _checks

    scenario = arguments.scenario(scenario)
    arguments.choice(engine, "engine", ("compiled", "reference"))
    checks = arguments.flag(checks, "checks")
    report = _checks.guard(scenario) if checks else None
    loop = build_loop(scenario)
    config = scenario.model_dump(mode="json")
    if getattr(scenario.plant, "stepped", False):  # a plant stepped from Python (MuJoCo's)
        result = run_stepped(loop, scenario.plant.build(scenario), config=config,
                             velocity=scenario.robot.initial_velocity)
    else:
        result = run(loop, config=config, engine=engine)
    if report is not None:
        attach_diagnostics(scenario, result, report)
    return result


def check_geometry(scenario: Scenario, plant) -> None:
    """Refuse an actuator whose wheel radius or track width is not the MuJoCo model's (one robot,
    one geometry): :class:`etsmc.plants.mujoco.PlantError`, one line naming both."""
    from etsmc.plants.mujoco import PlantError

    for key in ("wheel_radius", "track_width"):
        a = getattr(scenario.actuator, key, None)
        b = getattr(plant, key)
        if a is not None and not math.isclose(a, b, rel_tol=1e-9):
            raise PlantError(f"actuator.{key} = {a:g} m, but the model {plant.path} has "
                             f"{key} = {b:.6g} m: set actuator.{key} to the model's")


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
