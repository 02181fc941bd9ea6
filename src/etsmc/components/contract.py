"""The one contract of every component, the context its packing reads, and named layouts.

A component is a frozen, validated record (a pydantic dataclass: its fields are its parameters,
with their units and ranges in the field docstrings) with these class attributes and methods:

``role`` (class attribute)
    One of :data:`etsmc.components.ROLES`.
``name`` (class attribute) and the field ``kind``
    The kind, as a scenario names it (``kind: Literal["mine"] = "mine"``).
``compiled`` (class attribute, default ``True``)
    Whether its kernels are numba kernels (:func:`etsmc._kernel.kernel`) that the compiled loop
    can inline; ``False`` for kernels written in plain Python, which run in the Python driver
    (the same loop, run by Python: slow, correct).
``layout`` (class attribute, optional)
    The named offsets of its packed parameters (:func:`layout`); kernels read ``p[L.k_s]``,
    never a bare offset. ``check_component`` checks that ``pack`` gives at least this length.
``pack(ctx) -> p``
    Its parameters as one 1-D ``float64`` array, from the record and the :class:`Context`.
``initial_state(ctx) -> x0``
    Its memory at ``t = 0`` (1-D ``float64``, possibly empty), owned by the engine and updated in
    place by its kernels.
``conditions(ctx) -> rows`` and ``loop_conditions(ctx) -> rows`` (optional)
    Its rows of ``etsmc check`` (:class:`etsmc.checks.Row`), from the check's context
    (:class:`etsmc.conditions.CheckContext`: the scenario's a priori bounds, the scenario and
    what the components before it contribute, an observer's ``estimation(ctx)`` and a
    controller's ``command(ctx)``): ``etsmc check`` is the concatenation of what the components
    contribute (:mod:`etsmc.conditions`).

and its role's kernels (static methods), with the signatures of :data:`KERNELS`:

- controller: ``compute(p, x, t, dt, E, ref, d_hat) -> (V, s, x)`` and
  ``surface(p, x, E, ref) -> s`` (``etsmc.controllers.base``);
- observer: ``estimate(p, z, t, E, ref, dt, z_next) -> (d_hat, r)`` and
  ``commit(p, z_next, V, dt) -> z_next`` (``etsmc.observers.base``);
- trigger: ``check(p, w, t, E, d_hat, E_sent, d_sent, ref) -> (event, w)``;
- sensor: ``measure(p, w, k, q, noise) -> q_meas``, and ``noise_table(n, seed)`` (its random
  draws for a run, one row of zeros when it draws none) and ``random`` (whether it draws);
- actuator: ``apply(p, w, t, V, dt) -> V_applied``;
- plant: ``step(p, x, V, dt, a, b, dist, k, scratch)`` (in place) for a plant the loop steps, or
  ``stepped = True`` and ``build(scenario) -> object`` with ``reset(q0, velocity)``, ``pose()``
  and ``step(V, d, dt)`` for one stepped from Python (MuJoCo's); ``state_size`` (the pose first);
- reference: ``sample(t) -> (len(t), 7)``, ``end_time``, ``check_horizon(duration)``,
  ``bounds(duration, n)`` (no kernel: a reference is sampled before the loop).

:func:`etsmc.components.check.check_component` checks a class against this contract.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, field
from typing import Any

import numpy as np

KERNELS: dict[str, tuple[str, ...]] = {
    "controller": ("compute", "surface"), "observer": ("estimate", "commit"),
    "trigger": ("check",), "sensor": ("measure",), "actuator": ("apply",), "plant": ("step",),
    "reference": ()}
"""The kernels of each role (static methods of its components)."""


def layout(typename: str, *fields) -> Any:
    """Named offsets of a packed array: ``layout("Trigger", "delta", "weight")`` gives a named
    tuple whose ``delta`` is 0 and ``weight`` 1; a layout among the fields is included whole, its
    fields first (``layout("Proposed", SURFACE, "beta_1", ...)``). The result is a constant of
    compiled code (numba reads a global named tuple of integers as constants)."""
    names: list[str] = []
    for f in fields:
        names.extend(f._fields if hasattr(f, "_fields") else [f])
    return namedtuple(typename, names)(*range(len(names)))


ACTUATOR = layout("ActuatorHead", "observer_sees")
"""What every actuator's packed parameters start with, read by the engine
(:func:`etsmc.engine.observer_input`): the code of which command the observer's input term takes
(:data:`etsmc.actuators.limited.OBSERVER_SEES`: 0 commanded, 1 applied, 2 limited)."""
ACTUATOR_MEMORY = layout("ActuatorMemoryHead", "v_limited", "omega_limited")
"""What an actuator whose ``observer_sees`` code is 2 (limited) keeps at the head of its memory:
the command after its limits, before its faults."""


@dataclass(frozen=True)
class Context:
    """What every component's ``pack`` and ``initial_state`` are computed from: one record for
    every role, built once per run by :func:`etsmc.simulate.build_loop` (and by the robot loop at
    its first measurement)."""

    dt: float
    """The control step, s."""
    n_steps: int
    """Steps of the run (the run has ``n_steps + 1`` instants)."""
    surface: Any
    """The scenario's sliding surface (:class:`etsmc.surface.SurfaceParams`)."""
    q0: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """The true initial pose ``(x, y, theta)``."""
    E0: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """The error (2.2) the robot measures at ``t = 0`` (its sensor's first measurement)."""
    ref0: np.ndarray = field(default_factory=lambda: np.zeros(7))
    """The reference row at ``t = 0`` (:data:`etsmc.reference.REF_COLUMNS`)."""
    velocity0: tuple[float, float] = (0.0, 0.0)
    """The robot's body velocity ``(v, omega)`` at ``t = 0``."""
    seed: int = 0
    """The run's seed (:mod:`etsmc.randomness`)."""
    scenario: Any = None
    """The whole scenario, for a component that depends on another section (the dynamic plant
    on the actuator's free-wheel faults); ``None`` in the robot loop built from components."""

    @classmethod
    def of(cls, scenario, **changes) -> Context:
        """A context of ``scenario``: its step, number of steps, surface, initial pose and
        velocity and seed, with ``changes`` (``E0``, ``ref0``, ... for a packing at another
        point, as the theory checks evaluate a controller over a region)."""
        sim, robot = scenario.simulation, scenario.robot
        values = dict(dt=sim.dt, n_steps=sim.n_steps, surface=scenario.surface,
                      q0=np.array(robot.initial_pose, dtype=np.float64),
                      velocity0=tuple(robot.initial_velocity), seed=sim.seed, scenario=scenario)
        return cls(**(values | changes))


def packed(record, ctx: Context, state: bool = False) -> np.ndarray:
    """``record.pack(ctx)`` (or ``record.initial_state(ctx)`` when ``state``) as the contiguous
    1-D ``float64`` array the kernels read, checked against the contract as every driver
    uses it: a 1-D array of numbers (``inf`` allowed: an absent limit), at least as long as
    the record's ``layout`` names for its parameters. A broken component is a
    :class:`etsmc.components.ComponentError` naming its kind, never an IndexError inside a
    kernel."""
    from etsmc.components import ComponentError

    what = "initial_state(ctx)" if state else "pack(ctx)"
    where = f"{getattr(record, 'role', 'component')} kind {getattr(record, 'kind', '?')!r}"
    try:
        a = np.ascontiguousarray(record.initial_state(ctx) if state else record.pack(ctx),
                                 dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ComponentError(f"{where}: {what} is not an array of numbers ({exc})") from None
    if a.ndim != 1:
        raise ComponentError(f"{where}: {what} must be 1-D, got shape {a.shape}")
    short = None if state else layout_shortfall(type(record), a)
    if short:
        raise ComponentError(f"{where}: {short}")
    return a


def layout_shortfall(cls, p: np.ndarray) -> str | None:
    """The problem of packed parameters ``p`` shorter than the names of ``cls.layout`` (one
    wording for the drivers and :func:`etsmc.components.check_component`), or None."""
    names = getattr(cls, "layout", None)
    if names is not None and len(p) < len(names):
        return (f"pack(ctx) has {len(p)} values, its layout names {len(names)}: "
                f"{', '.join(names._fields)}")
    return None


__all__ = ["ACTUATOR", "ACTUATOR_MEMORY", "KERNELS", "Context", "layout", "layout_shortfall", "packed"]
