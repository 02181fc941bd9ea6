"""A differential-drive actuator with limits and scheduled faults (beyond the article; faults
are the future work its Section 5 names).

At each step the held command ``V = (v, omega)`` becomes the applied one in this order:

1. body limits ``|v| <= v_max``, ``|omega| <= omega_max`` (each clipped);
2. acceleration limits ``|v'| <= accel_max``, ``|omega'| <= alpha_max`` against the previous
   applied command before faults (the motor set-points are rate-limited); at the first step the
   previous command is the robot's initial velocity (``robot.initial_velocity``, at rest by
   default), so a robot at rest is not handed a full-speed command at ``t = 0``;
3. wheel limits: the wheel speeds ``w_R = (v + omega L / 2) / r``, ``w_L = (v - omega L / 2) / r``
   (wheel radius ``r``, track width ``L``) are scaled together so that both stay within
   ``wheel_speed_max`` (the turning radius is kept). A step that the wheel limit scales down may
   change faster than 2 allows (the hard limit wins);
4. faults, each from its start time on: ``effectiveness`` (the wheel delivers ``value`` times its
   speed, ``0 <= value``), ``bias`` (adds ``value`` rad/s to the wheel speed), ``stuck`` (the
   wheel does not turn). A ``free`` (free-spinning) wheel transmits no torque: that needs a plant
   with dynamics (``[plant] kind = "dynamic"``), where it is applied;
5. the wheel-speed limit once more, on each faulty wheel: a motor cannot turn faster than it can,
   whatever the fault, so a bias that would drive a wheel past ``wheel_speed_max`` saturates it
   there. Limits 1 and 3 then hold for the applied command before faults, and the wheel-speed
   limit for the applied command always (faults included).

The applied command is ``v = r (w_R + w_L) / 2``, ``omega = r (w_R - w_L) / L``.
"""

from __future__ import annotations

import math
import warnings
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc._kernel import kernel
from etsmc.components import register
from etsmc.components.contract import ACTUATOR, ACTUATOR_MEMORY, Context, layout
from etsmc.conditions import CheckContext, Row
from etsmc.params import STRICT, Positive, StageWarning

FAULT_CODES = {"effectiveness": 0, "bias": 1, "stuck": 2, "free": 3}
WHEELS = {"right": 0, "left": 1}
L = layout("LimitedActuator", ACTUATOR, "v_max", "omega_max", "wheel_max", "r", "track",
           "accel_max", "alpha_max", "n_faults")
"""Packed parameters (the head); the faults follow, :data:`FAULT` each."""
FAULT = layout("Fault", "code", "wheel", "start", "value")
"""One fault's packed row, from ``len(L)`` on."""
W = layout("LimitedActuatorState", ACTUATOR_MEMORY)
"""The memory: the limited command before faults (the initial velocity at first)."""
OBSERVER_SEES = {"commanded": 0.0, "applied": 1.0, "limited": 2.0}
"""Codes of ``observer_sees`` in ``p[L.observer_sees]``; with 2 the engine reads the limited
command from the memory's head (:data:`etsmc.components.contract.ACTUATOR_MEMORY`)."""

Limit = Annotated[float, Field(gt=0.0)]


@dataclass(frozen=True, config=STRICT)
class Fault:
    """One scheduled actuator fault."""

    kind: Literal["effectiveness", "bias", "stuck", "free"]
    wheel: Literal["right", "left"]
    start: Annotated[float, Field(ge=0.0)] = 0.0
    """Time from which the fault acts, s."""
    value: float = 0.0
    """``effectiveness``: the factor (``>= 0``; 1 is healthy); ``bias``: rad/s added to the wheel
    speed; unused by ``stuck`` and ``free``."""

    def __post_init__(self):
        if self.kind == "effectiveness" and not 0.0 <= self.value:
            raise ValueError(f"an effectiveness fault needs value >= 0, got {self.value}")


@kernel
def _clip(x: float, lim: float) -> float:
    return -lim if x < -lim else (lim if x > lim else x)


@kernel
def limited_apply(p: np.ndarray, w: np.ndarray, t: float, V, dt: float):
    """The applied command of the module docstring; ``w`` holds the previous applied command
    before faults (updated in place)."""
    r, track = p[L.r], p[L.track]
    v = _clip(V[0], p[L.v_max])
    om = _clip(V[1], p[L.omega_max])
    v = w[W.v_limited] + _clip(v - w[W.v_limited], p[L.accel_max] * dt)
    om = w[W.omega_limited] + _clip(om - w[W.omega_limited], p[L.alpha_max] * dt)
    wr, wl = (v + om * track / 2.0) / r, (v - om * track / 2.0) / r
    big = max(abs(wr), abs(wl))
    if big > p[L.wheel_max]:
        wr, wl = wr * p[L.wheel_max] / big, wl * p[L.wheel_max] / big
        v, om = r * (wr + wl) / 2.0, r * (wr - wl) / track
    w[W.v_limited], w[W.omega_limited] = v, om
    if int(p[L.n_faults]) == 0:
        return v, om
    wr, wl = (v + om * track / 2.0) / r, (v - om * track / 2.0) / r
    for i in range(int(p[L.n_faults])):
        j = len(L) + len(FAULT) * i
        if t < p[j + FAULT.start] - 1e-12:
            continue
        code, val = int(p[j + FAULT.code]), p[j + FAULT.value]
        right = p[j + FAULT.wheel] == 0.0
        if code == 0:
            wr, wl = (wr * val, wl) if right else (wr, wl * val)
        elif code == 1:
            wr, wl = (wr + val, wl) if right else (wr, wl + val)
        elif code == 2:
            wr, wl = (0.0, wl) if right else (wr, 0.0)
    wr, wl = _clip(wr, p[L.wheel_max]), _clip(wl, p[L.wheel_max])  # 5: a motor's own limit
    return r * (wr + wl) / 2.0, r * (wr - wl) / track


@register
@dataclass(frozen=True, config=STRICT)
class LimitedActuator:
    """Velocity, wheel-speed and acceleration limits and scheduled faults (module docstring).
    Defaults: no limit, the geometry of the shipped MuJoCo robot."""

    kind: Literal["limited"] = "limited"
    v_max: Limit | None = None
    """Largest ``|v|``, m/s (None: no limit, as for every limit below)."""
    omega_max: Limit | None = None
    """Largest ``|omega|``, rad/s."""
    wheel_speed_max: Limit | None = None
    """Largest wheel speed, rad/s."""
    wheel_radius: Positive = 0.05
    """Wheel radius ``r``, m."""
    track_width: Positive = 0.3
    """Distance ``L`` between the wheels, m."""
    accel_max: Limit | None = None
    """Largest ``|v'|``, m/s^2."""
    alpha_max: Limit | None = None
    """Largest ``|omega'|``, rad/s^2."""
    faults: tuple[Fault, ...] = ()
    """Scheduled faults."""
    observer_sees: Literal["limited", "applied", "commanded"] = "limited"
    """Which command the observer's input term ``B(E) V`` uses: ``limited``, the command after
    the limits and before the faults (the robot knows its limits, not its faults: a fault then
    reaches the observer as a matched disturbance); ``applied``, after the faults too (the robot
    measures its wheel speeds); ``commanded``, the controller's (it knows nothing). The
    saturation and fault studies (``docs/stages.md``) show what the choice does."""
    name: ClassVar[str] = "limited"
    role: ClassVar[str] = "actuator"
    layout: ClassVar = L

    def __post_init__(self):
        # faults act from their start on and compose in their listed order on a wheel (factors
        # multiply, biases add, stuck wins): valid, but rarely what two entries were meant to say
        for i, f in enumerate(self.faults):
            for j, g in enumerate(self.faults[:i]):
                if g.wheel == f.wheel:
                    warnings.warn(f"actuator.faults.{i} and actuator.faults.{j} both act on the "
                                  f"{f.wheel} wheel from t = {max(f.start, g.start):g} s: they "
                                  "compose in their listed order (effectiveness factors multiply, "
                                  "biases add, a stuck wheel stays stuck)", StageWarning,
                                  stacklevel=2)
                    return

    def pack(self, ctx: Context) -> np.ndarray:
        """Layout :data:`L`, then a :data:`FAULT` row per fault."""
        lim = lambda x: math.inf if x is None else x
        head = [OBSERVER_SEES[self.observer_sees], lim(self.v_max),
                lim(self.omega_max), lim(self.wheel_speed_max), self.wheel_radius,
                self.track_width, lim(self.accel_max), lim(self.alpha_max),
                float(len(self.faults))]
        rows = [[float(FAULT_CODES[f.kind]), float(WHEELS[f.wheel]), f.start, f.value]
                for f in self.faults]
        return np.array(head + [x for row in rows for x in row], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """Layout :data:`W` at ``t = 0``: the previous applied command is the robot's initial
        body velocity ``ctx.velocity0`` (m/s, rad/s; at rest by default), against which the
        acceleration limits act at the first step."""
        return np.array([float(ctx.velocity0[0]), float(ctx.velocity0[1])], dtype=np.float64)

    def free_wheels(self) -> tuple[float, float]:
        """Start times of ``free`` faults (right, left); ``inf`` where none."""
        out = [math.inf, math.inf]
        for f in self.faults:
            if f.kind == "free":
                out[WHEELS[f.wheel]] = min(out[WHEELS[f.wheel]], f.start)
        return out[0], out[1]

    def loop_conditions(self, ctx: CheckContext) -> list[Row]:
        """The reference against the wheel-speed limit (beyond the article): ``(v_m + omega_m L
        / 2) / r <= wheel_speed_max``, none without a limit; the velocity limits are checked when
        the scenario is loaded (a path beyond them is refused)."""
        if self.wheel_speed_max is None:
            return []
        need = (ctx.v_m + ctx.omega_m * self.track_width / 2.0) / self.wheel_radius
        return [Row("actuator.wheel_speed", "The reference within the wheel-speed limit",
                    "actuator", f"(v_m + omega_m L / 2) / r <= wheel_speed_max = "
                    f"{self.wheel_speed_max:g} rad/s", f"{need:.4g} rad/s",
                    need <= self.wheel_speed_max, "the reference alone asks more than the "
                    "wheels give: expect saturation along the path and a tracking error that "
                    "stays", {"required": self.wheel_speed_max, "actual": need})]

    apply = staticmethod(limited_apply)
