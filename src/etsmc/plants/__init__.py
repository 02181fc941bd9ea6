"""Plants: what the robot is (the last stage of the loop).

Contract: a plant holds only its parameters, packed by ``pack()``; its state ``x`` (1-D
``float64``, the pose ``(x, y, theta)`` first) starts at ``initial_state(q0)`` and is owned by
the engine; the kernel

``step(p, x, V, dt, a, b, dist, k, scratch)``

advances ``x`` in place over ``[t_k, t_k + dt)`` with the applied command ``V`` held, by the
explicit Runge-Kutta method ``(a, b)`` with the disturbance ``dist[:, k, i]`` at the stage times
(:func:`etsmc.signals.sample_stages`). The kinematic plant (2.1) is the article's; the dynamic
plant adds mass, inertia and wheel motors; the MuJoCo plant (:mod:`etsmc.plants.mujoco`, an
optional extra) cannot be compiled and is stepped from Python by
:func:`etsmc.engine.run_stepped`.
"""

from __future__ import annotations

from etsmc.plants.dynamic import DynamicPlant
from etsmc.plants.kinematic import KinematicPlant

COMPILED_PLANTS = {cls.name: cls for cls in (KinematicPlant, DynamicPlant)}
"""Plants the compiled engine runs (kernel codes in :mod:`etsmc.dispatch`)."""
