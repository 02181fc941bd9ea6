"""Actuators: what the robot applies of the commanded ``(v, omega)`` (the stage after the
controller's zero-order hold).

Contract (:mod:`etsmc.components.contract`): an actuator holds only its parameters, packed by
``pack(ctx)``; its memory ``w`` (1-D ``float64``) starts at ``initial_state(ctx)`` and is owned by
the engine; the kernel

``apply(p, w, t, V, dt) -> V_applied``

runs at every step on the held command ``V`` and returns the command the plant receives (limits,
rate limits, faults). Its packed parameters start with the code of which command the observer's
input term sees (:data:`etsmc.components.contract.ACTUATOR`, ``observer_sees``, a documented
modelling choice): 1 the applied one, 0 the commanded one, 2 the limited one before faults, which
the actuator then keeps at the head of its memory
(:data:`~etsmc.components.contract.ACTUATOR_MEMORY`).
"""

from __future__ import annotations

from etsmc.actuators.ideal import IdealActuator
from etsmc.actuators.limited import Fault, LimitedActuator

__all__ = ["ACTUATORS", "Fault", "IdealActuator", "LimitedActuator"]


def __getattr__(name: str):
    """``ACTUATORS``: the registered actuator kinds (:func:`etsmc.components.kinds`), shipped and
    installed alike."""
    if name == "ACTUATORS":
        from etsmc.components import kinds

        return kinds("actuator")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
