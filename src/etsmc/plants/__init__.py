"""Plants: what the robot is (the last stage of the loop).

Contract (:mod:`etsmc.components.contract`): a plant holds only its parameters, packed by
``pack(ctx)``; its state ``x`` (1-D ``float64`` of ``state_size`` values, the pose
``(x, y, theta)`` first) starts at ``initial_state(ctx)`` and is owned by the engine; the kernel

``step(p, x, V, dt, a, b, dist, k, scratch)``

advances ``x`` in place over ``[t_k, t_k + dt)`` with the applied command ``V`` held, by the
explicit Runge-Kutta method ``(a, b)`` with the disturbance ``dist[:, k, i]`` at the stage times
(:func:`etsmc.signals.sample_stages`). The kinematic plant (2.1) is the article's; the dynamic
plant adds mass, inertia and wheel motors; the MuJoCo plant (:mod:`etsmc.plants.mujoco`, an
optional extra) cannot be compiled: it says so (``stepped = True``), is built by its ``build``
and stepped from Python by :func:`etsmc.engine.run_stepped`.
"""

from __future__ import annotations

from etsmc.plants.dynamic import DynamicPlant
from etsmc.plants.kinematic import KinematicPlant

__all__ = ["COMPILED_PLANTS", "PLANTS", "DynamicPlant", "KinematicPlant"]


def __getattr__(name: str):
    """``PLANTS``: every registered plant kind; ``COMPILED_PLANTS``: those the loop steps (not
    ``stepped`` from Python) (:func:`etsmc.components.kinds`)."""
    if name in ("PLANTS", "COMPILED_PLANTS"):
        from etsmc.components import kinds

        every = kinds("plant")
        return every if name == "PLANTS" else {k: c for k, c in every.items()
                                                 if not getattr(c, "stepped", False)}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
