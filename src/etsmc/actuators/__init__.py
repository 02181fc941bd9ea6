"""Actuators: what the robot applies of the commanded ``(v, omega)`` (the stage after the
controller's zero-order hold).

Contract: an actuator holds only its parameters, packed by ``pack(dt)``; its memory ``w``
(1-D ``float64``) starts at ``initial_state()`` and is owned by the engine; the kernel

``apply(p, w, t, V, dt) -> V_applied``

runs at every step on the held command ``V`` and returns the command the plant receives (limits,
rate limits, faults). ``p[0]`` says which command the observer's input term sees
(``observer_sees``, a documented modelling choice): 1 the applied one, 0 the commanded one, 2 the
limited one before faults, which the actuator then keeps in ``w[0:2]``.
"""

from __future__ import annotations

from etsmc.actuators.ideal import IdealActuator
from etsmc.actuators.limited import Fault, LimitedActuator

ACTUATORS = {cls.name: cls for cls in (IdealActuator, LimitedActuator)}

__all__ = ["ACTUATORS", "Fault", "IdealActuator", "LimitedActuator"]
