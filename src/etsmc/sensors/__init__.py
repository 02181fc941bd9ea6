"""Sensors: what the robot side measures of the pose (the first stage of the loop).

Contract (same pattern as controllers, observers and triggers): a sensor holds only its
parameters, packed by ``pack(ctx)``; its memory ``w`` (1-D ``float64``, the last measurement)
starts at ``initial_state(ctx)`` and is owned by the engine; the kernel

``measure(p, w, k, q, noise) -> q_meas``

returns the measured pose at step ``k`` from the true pose ``q`` and three standard-normal draws
``noise`` (sampled before the loop from ``noise_table(n, seed)`` with the run's seed, :mod:`etsmc.randomness`).
The trigger, the observer and the controller see ``q_meas``; the metrics see the true pose.
"""

from __future__ import annotations

from etsmc.sensors.ideal import IdealSensor
from etsmc.sensors.noisy import NoisySensor

__all__ = ["SENSORS", "IdealSensor", "NoisySensor"]


def __getattr__(name: str):
    """``SENSORS``: the registered sensor kinds (:func:`etsmc.components.kinds`), shipped and
    installed alike."""
    if name == "SENSORS":
        from etsmc.components import kinds

        return kinds("sensor")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
