"""Kernel codes: how the compiled engine reaches a component's kernels.

Each role of the component contracts (controller ``compute`` / ``surface``, observer ``estimate`` /
``commit``, trigger ``check``) has a tuple of the kernels that exist for it; a kernel's *code* is
its index there. The dispatch kernels below take a code and call that kernel. Because every
branch is an ordinary call of a kernel, numba inlines all of them into the engine loop, which is
compiled once for every combination and cached on disk, and the loop ran as fast as the loop
compiled for a single combination that it replaced (the branches are on loop constants).

The ``if`` chains follow the order of the tuples; ``tests/test_conformance.py`` checks every
code against its kernel. A new component adds its kernels to the tuples and one branch per role.
"""

from __future__ import annotations

from etsmc._kernel import kernel
from etsmc.actuators.ideal import ideal_apply
from etsmc.actuators.limited import limited_apply
from etsmc.controllers.fc import fc_compute, fc_surface
from etsmc.controllers.fsmc import fsmc_compute, fsmc_surface
from etsmc.controllers.nath import nath_compute, nath_surface
from etsmc.controllers.proposed import proposed_compute, proposed_surface
from etsmc.observers.adaptive import adaptive_commit, adaptive_estimate
from etsmc.observers.channels import channel_commit
from etsmc.observers.do1 import do1_estimate
from etsmc.observers.do2 import do2_estimate
from etsmc.observers.null import null_commit, null_estimate
from etsmc.plants.dynamic import dynamic_step
from etsmc.plants.kinematic import kinematic_step
from etsmc.sensors.ideal import ideal_measure
from etsmc.sensors.noisy import noisy_measure
from etsmc.triggers.article import article_check
from etsmc.triggers.every_step import every_step_check
from etsmc.triggers.nath import nath_check
from etsmc.triggers.periodic import periodic_check

COMPUTE = (proposed_compute, fsmc_compute, fc_compute, nath_compute)
SURFACE = (proposed_surface, fsmc_surface, fc_surface, nath_surface)
ESTIMATE = (adaptive_estimate, do1_estimate, do2_estimate, null_estimate)
COMMIT = (adaptive_commit, channel_commit, null_commit)
CHECK = (every_step_check, periodic_check, article_check, nath_check)
MEASURE = (ideal_measure, noisy_measure)
APPLY = (ideal_apply, limited_apply)
STEP = (kinematic_step, dynamic_step)
ROLES = {"controller.compute": COMPUTE, "controller.surface": SURFACE,
         "observer.estimate": ESTIMATE, "observer.commit": COMMIT, "trigger.check": CHECK,
         "sensor.measure": MEASURE, "actuator.apply": APPLY, "plant.step": STEP}
N_CODES = len(ROLES)


def codes(controller, observer, trigger, sensor=None, actuator=None, plant=None):
    """``(compute, surface, estimate, commit, check, measure, apply, step)`` codes of one
    combination's kernels (the ideal sensor and actuator and the kinematic plant by default; a
    plant without a compiled ``step``, MuJoCo's, gets code -1)."""
    found = []
    stages = [("sensor.measure", sensor.measure if sensor is not None else ideal_measure),
              ("actuator.apply", actuator.apply if actuator is not None else ideal_apply)]
    for role, fn in (("controller.compute", controller.compute),
                     ("controller.surface", controller.surface),
                     ("observer.estimate", observer.estimate),
                     ("observer.commit", observer.commit), ("trigger.check", trigger.check),
                     *stages):
        table = ROLES[role]
        hits = [i for i, k in enumerate(table) if k is fn]
        if not hits:
            raise ValueError(f"{role} kernel {getattr(fn, '__name__', fn)!r} is not registered in "
                             "etsmc.dispatch; add it there or use engine='reference'")
        found.append(hits[0])
    step = kinematic_step if plant is None else getattr(plant, "step", None)
    found.append(STEP.index(step) if step in STEP else -1)
    return tuple(found)


@kernel
def controller_compute(code, p, x, t, dt, E, ref, d_hat):
    """The controller ``compute`` kernel of code ``code`` (see :data:`COMPUTE`)."""
    if code == 0:
        return proposed_compute(p, x, t, dt, E, ref, d_hat)
    if code == 1:
        return fsmc_compute(p, x, t, dt, E, ref, d_hat)
    if code == 2:
        return fc_compute(p, x, t, dt, E, ref, d_hat)
    return nath_compute(p, x, t, dt, E, ref, d_hat)


@kernel
def controller_surface(code, p, x, E, ref):
    """The controller ``surface`` kernel of code ``code`` (see :data:`SURFACE`)."""
    if code == 0:
        return proposed_surface(p, x, E, ref)
    if code == 1:
        return fsmc_surface(p, x, E, ref)
    if code == 2:
        return fc_surface(p, x, E, ref)
    return nath_surface(p, x, E, ref)


@kernel
def observer_estimate(code, p, z, t, E, ref, dt, out):
    """The observer ``estimate`` kernel of code ``code`` (see :data:`ESTIMATE`)."""
    if code == 0:
        return adaptive_estimate(p, z, t, E, ref, dt, out)
    if code == 1:
        return do1_estimate(p, z, t, E, ref, dt, out)
    if code == 2:
        return do2_estimate(p, z, t, E, ref, dt, out)
    return null_estimate(p, z, t, E, ref, dt, out)


@kernel
def observer_commit(code, p, z_next, V, dt):
    """The observer ``commit`` kernel of code ``code`` (see :data:`COMMIT`)."""
    if code == 0:
        return adaptive_commit(p, z_next, V, dt)
    if code == 1:
        return channel_commit(p, z_next, V, dt)
    return null_commit(p, z_next, V, dt)


@kernel
def trigger_check(code, p, w, t, E, d_hat, E_sent, d_sent, ref):
    """The trigger ``check`` kernel of code ``code`` (see :data:`CHECK`)."""
    if code == 0:
        return every_step_check(p, w, t, E, d_hat, E_sent, d_sent, ref)
    if code == 1:
        return periodic_check(p, w, t, E, d_hat, E_sent, d_sent, ref)
    if code == 2:
        return article_check(p, w, t, E, d_hat, E_sent, d_sent, ref)
    return nath_check(p, w, t, E, d_hat, E_sent, d_sent, ref)


@kernel
def sensor_measure(code, p, w, k, q, noise):
    """The sensor ``measure`` kernel of code ``code`` (see :data:`MEASURE`)."""
    if code == 0:
        return ideal_measure(p, w, k, q, noise)
    return noisy_measure(p, w, k, q, noise)


@kernel
def actuator_apply(code, p, w, t, V, dt):
    """The actuator ``apply`` kernel of code ``code`` (see :data:`APPLY`)."""
    if code == 0:
        return ideal_apply(p, w, t, V, dt)
    return limited_apply(p, w, t, V, dt)


@kernel
def plant_step(code, p, x, V, dt, a, b, dist, k, scratch):
    """The plant ``step`` kernel of code ``code`` (see :data:`STEP`)."""
    if code == 0:
        kinematic_step(p, x, V, dt, a, b, dist, k, scratch)
    else:
        dynamic_step(p, x, V, dt, a, b, dist, k, scratch)
