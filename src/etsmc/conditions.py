"""The records of ``etsmc check`` that components write and read: a row (:class:`Row`), the a
priori bounds (:class:`Bounds`), and the context a component's ``conditions`` receives
(:class:`CheckContext`: the bounds, the scenario, and what the components evaluated before it
contribute).

``etsmc check`` (:func:`etsmc.checks.check`) is the scenario's assumptions followed by what the
components contribute, in the fixed role order :data:`ROLE_ORDER`:

1. each component, in that order, may first contribute a result that later components read, by
   the method its role names in :data:`CONTRIBUTIONS`: an observer's ``estimation(ctx)`` (its a
   priori estimation bounds, :class:`Estimation`, read by the controller's Theorem 3 and the
   trigger's Theorem 4), a controller's ``command(ctx)`` (the bound of its command and its
   event-triggered gains, :class:`Command`, read by the trigger's (3.45) and (3.49)); the result
   becomes the field of the context that the table names, and ``None`` stays there when the
   component has no such method (or returns ``None``);
2. then its rows: ``conditions(ctx)``, the article's conditions on it or its own theory;
3. after every component's ``conditions``, the rows of the sampled loop and of the hardware
   (found by this project, beyond the article): ``loop_conditions(ctx)``, in the same order.

A component that needs a quantity no earlier component provides says so in a row (the
controller's Theorem 3 rows need ``ctx.estimation``; the observer's "no a priori residual set"
row says that it is missing). Nothing in this module imports a component: every role reads
another's result through the context, never by asking what kind it is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["CONTRIBUTIONS", "ROLE_ORDER", "Bounds", "CheckContext", "Command", "Estimation",
           "EventGains", "Row", "fmt", "hold_time", "pairs", "verdict"]

ROLE_ORDER = ("reference", "observer", "controller", "trigger", "sensor", "actuator", "plant")
"""The order in which components contribute their results and rows (module docstring): the
observer before the controller that reads its estimation bounds, the controller before the
trigger that reads its gains."""

CONTRIBUTIONS: dict[str, tuple[str, str]] = {"observer": ("estimation", "estimation"),
                                             "controller": ("command", "command")}
"""``{role: (method, context field)}``: the one result a component of the role may contribute
to the rows of the components after it (module docstring)."""


@dataclass(frozen=True)
class Row:
    """One condition of the article, evaluated for a scenario."""

    key: str
    """Stable identifier, e.g. ``"assumption1.g"``."""
    condition: str
    equation: str
    required: str
    actual: str
    holds: bool | None
    consequence: str = ""
    """What to expect when it is violated."""
    values: dict = field(default_factory=dict)
    """The numbers behind ``required`` and ``actual`` (JSON-safe)."""

    def __post_init__(self):
        if self.holds is not None:  # a NumPy bool would escape ``holds is False``
            object.__setattr__(self, "holds", bool(self.holds))

    @property
    def readings(self) -> dict[str, bool]:
        """The verdict under each reading of the article (``{}`` for a row that depends on
        none); ``holds`` is the verdict under :attr:`reading`, the default."""
        return self.values.get("readings", {})

    @property
    def reading(self) -> str | None:
        """The default reading (``None`` for a row that depends on none)."""
        return self.values.get("reading")

    def holds_text(self) -> str:
        """``yes``, ``NO`` or ``-``, and for a row that depends on a reading the readings whose
        verdict differs from the default's (or that every reading agrees)."""
        word = {True: "yes", False: "NO", None: "-"}
        if not self.readings:
            return word[self.holds]
        differ = [f"{k}: {word[v]}" for k, v in self.readings.items() if v != self.holds]
        return (f"{word[self.holds]} ({'; '.join(differ)})" if differ
                else f"{word[self.holds]} (every reading)")

    def warning(self) -> str:
        """The one-line warning of a violated condition."""
        eq = self.equation if self.equation.startswith("(") else f"({self.equation})"
        how = f" (reading {self.reading}; {self.holds_text()})" if self.readings else ""
        return (f"{self.condition} {eq} violated{how}: required {self.required}, "
                f"actual {self.actual}" + (f": {self.consequence}" if self.consequence else ""))


@dataclass(frozen=True)
class Bounds:
    """A priori bounds of a scenario (:mod:`etsmc.checks`' docstring)."""

    T: float
    dt: float
    v_m: float
    omega_m: float
    g: float
    t_g: float
    """A time at which ``|omega_r|`` is smallest."""
    omega_dot_m: float
    x_m: float
    y_m: float
    d_bar: np.ndarray
    d_dot_bar: np.ndarray
    b_bar: float
    delta_bar: np.ndarray
    E0: np.ndarray
    s0: np.ndarray


@dataclass(frozen=True)
class Estimation:
    """An observer's a priori bounds of its estimation error, for the rows of the components
    after it (the controller's Theorem 3, the trigger's Theorem 4)."""

    by_reading: dict[str, tuple[np.ndarray, np.ndarray]]
    """``{reading: (Gamma, gamma)}``: the bound ``Gamma`` (shape (2,)) of the estimation error's
    rate and the residual set ``gamma`` (shape (2,)) of ``Delta - d_hat`` (Theorem 1), under each
    reading of :data:`etsmc.theory.GAMMA_READINGS` (the default first), or one entry ``"-"``
    where nothing depends on a reading."""
    level: np.ndarray | None = None
    """The level ``r_bar`` (shape (2,)) its adaptive gain tends to (Theorem 2); ``None`` for an
    observer without one."""

    @property
    def default(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Gamma, gamma)`` under the default reading."""
        return self.by_reading[next(iter(self.by_reading))]


@dataclass(frozen=True)
class EventGains:
    """The gains of the event-triggered law (3.42) that Theorem 4's (3.45) bounds."""

    beta2: float
    beta3: float
    """``beta_3`` in ``beta_1 = |E_x_k| + beta_3``."""
    k_s: float


@dataclass(frozen=True)
class Command:
    """A controller's contribution to the trigger's rows: an a priori bound of its command and,
    for the event-triggered law (3.42), its gains."""

    sup: Callable[[float], tuple[float, float]] | None = None
    """``t -> (v_bar, omega_bar)``: an upper bound of ``|v|``, ``|omega|`` over Assumption 2's
    region and the reference's range at time ``t`` (s), (3.49)'s ``Gamma`` reads it; ``None``:
    no bound (the check then estimates the supremum on a grid)."""
    event_gains: EventGains | None = None
    """(3.42)'s gains; ``None`` for a law that is not (3.42) (no Theorem 4 rows)."""


@dataclass(frozen=True)
class CheckContext(Bounds):
    """What a component's ``conditions(ctx)`` and ``loop_conditions(ctx)`` read: the a priori
    :class:`Bounds` (its fields, so a component written for the bounds alone still works), the
    scenario, and the results of the components evaluated before it (module docstring)."""

    scenario: Any = None
    """The scenario (:class:`etsmc.config.Scenario`): its surface, simulation and components."""
    estimation: Estimation | None = None
    """The observer's (``None``: it gives no a priori bound, or not yet evaluated)."""
    command: Command | None = None
    """The controller's (``None``: it contributes nothing, or not yet evaluated)."""

    @classmethod
    def of(cls, bounds: Bounds, scenario: Any) -> CheckContext:
        """The context of ``scenario`` before any component contributed."""
        return cls(**{k: getattr(bounds, k) for k in Bounds.__dataclass_fields__},
                   scenario=scenario)

    @property
    def bounds(self) -> Bounds:
        """The a priori bounds alone."""
        return Bounds(**{k: getattr(self, k) for k in Bounds.__dataclass_fields__})


def fmt(x: float) -> str:
    """A bound as a row shows it: four significant digits, ``inf`` for an infinite one."""
    return "inf" if math.isinf(x) else f"{x:.4g}"


def verdict(verdicts: dict[str, bool]) -> tuple[bool, dict]:
    """``holds`` (the first, default, reading's verdict) and the ``values`` entries that name
    every reading; a single entry is no reading (``{}``)."""
    first = next(iter(verdicts))
    if len(verdicts) == 1:
        return bool(verdicts[first]), {}
    return bool(verdicts[first]), {"readings": {k: bool(v) for k, v in verdicts.items()},
                                   "reading": first}


def pairs(by: dict[str, np.ndarray], show: Callable[[float], str] = fmt) -> str:
    """``(a, b)`` of the default reading, and ``[other: (c, d)]`` for each other reading."""
    items = [(k, f"({show(v[0])}, {show(v[1])})") for k, v in by.items()]
    head = items[0][1]
    return head + "".join(f" [{k}: {v}]" for k, v in items[1:]) if len(items) > 1 else head


def hold_time(trig, dt: float) -> tuple[float, str]:
    """How long the engine holds a command, s, and in words: what the trigger declares
    (``hold(dt) -> (h, words)``, or the number of steps of a period, ``hold_steps(dt)``), else
    at least one step for an event-triggered command, held from one event to the next (no a
    priori longest hold)."""
    hold = getattr(trig, "hold", None)
    if callable(hold):
        return hold(dt)
    steps = getattr(trig, "hold_steps", None)
    if steps is not None:
        n = steps(dt)
        return n * dt, f"h = the period, {n} step{'s' * (n != 1)} = {n * dt:g} s"
    return dt, (f"h >= dt = {dt:g} s (held until the next event: the row is necessary, not "
                "sufficient)")
