"""A Gymnasium policy as a benchmark entry: ``etsmc bench --controller module:callable``.

A policy maps an observation of ``etsmc/Tracking-v0`` to an action (:mod:`etsmc.interop.gym`).
To score it on the same tasks, draws and stages as every other entry (sensor, channel, actuator,
plant), it is wrapped as a plain-Python controller component (:func:`component`), which the
engine's Python driver runs where any controller runs: at each sample the component builds the
environment's observation from what a controller receives (:func:`etsmc.interop.gym.observation`
of the measured error ``E``, the time, the reference row and the last command it returned) and
returns the policy's action, clipped to the environment's action space
(:func:`etsmc.interop.gym.action_space` of the task's scenario), as the command. It ignores the
observer's estimate (the observation has none); the entry runs with the suite's ``[custom]``
observer and trigger (``none`` and ``every_step``), so that with an ideal channel it sees at
every step exactly the observation the environment gives.

Before the suite starts the policy is called on a designed observation (:func:`designed`: that
of the first task's first pose at ``t = 0``); an exception, an action that is not 2 numbers or a
non-finite one is a one-line :class:`~etsmc.bench.suite.BenchError`. During the runs an
exception or a wrong shape fails that (entry, task) (every pose diverged, the error listed), and
a non-finite action stops the run as singular (diverged), as any controller's would.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

from etsmc import arguments
from etsmc.bench.suite import BenchError
from etsmc.components.contract import Context, layout
from etsmc.params import STRICT

L = layout("Policy", "v_max", "omega_max")
"""The packed parameters of a policy component: its action space's bounds, m/s and rad/s."""
X = layout("PolicyState", "v", "omega")
"""Its state: the last command it returned (the observation's last entries)."""


def _gym():
    try:
        from etsmc.interop import gym
    except ImportError:
        raise BenchError("a Gymnasium policy (--controller module:callable) needs Gymnasium: "
                         "pip install 'etsmc[gym]'") from None
    return gym


def kind_of(spec: str, policy: Callable) -> str:
    """The kind (and entry name) of policy ``spec``: the callable's name (its class's for an
    instance), as an identifier: ``examples.policy:proportional`` is ``proportional``."""
    name = getattr(policy, "__name__", None) or type(policy).__name__
    name = re.sub(r"\W", "_", name).strip("_").lower() or "policy"
    return name if name[0].isalpha() else f"policy_{name}"


def component(spec: str, policy: Callable) -> type:
    """A controller component class (kind :func:`kind_of`, plain Python) running ``policy``
    (module docstring); not registered (:func:`etsmc.components.register` it)."""
    gym = _gym()
    kind = kind_of(spec, policy)
    where = f"policy {spec}"

    def compute(p, x, t, dt, E, ref, d_hat):
        obs = gym.observation(E, t, ref, (x[X.v], x[X.omega]))
        a = arguments.vector(policy(obs), 2, where, key="its action", finite=False,
                             labels=gym.ACTION_LABELS)
        # the environment's clipping; a non-finite action (which the environment refuses) is
        # kept, so that the engine stops the run as singular: the policy diverged there
        v = min(max(a[0], -p[L.v_max]), p[L.v_max]) if math.isfinite(a[0]) else a[0]
        w = min(max(a[1], -p[L.omega_max]), p[L.omega_max]) if math.isfinite(a[1]) else a[1]
        x[X.v], x[X.omega] = v, w
        return (v, w), (E[0], E[2]), x

    def surface(p, x, E, ref):
        # a policy has no sliding variable; the log shows (E_x, E_theta), as for the examples
        return E[0], E[2]

    def pack(self, ctx: Context) -> np.ndarray:
        return np.ascontiguousarray(gym.action_space(ctx.scenario).high, dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        return np.zeros(len(X))  # no command before the first, as the environment's

    namespace = {
        "__annotations__": {"kind": Literal[kind], "name": ClassVar[str],
                            "role": ClassVar[str], "layout": ClassVar, "compiled": ClassVar[bool],
                            "policy": ClassVar[str], "target": ClassVar},
        "__doc__": f"The Gymnasium policy {spec} as a controller (:mod:`etsmc.bench.policy`).",
        "__module__": __name__, "kind": kind, "name": kind, "role": "controller", "layout": L,
        "compiled": False, "policy": spec, "target": staticmethod(policy), "pack": pack,
        "initial_state": initial_state, "compute": staticmethod(compute), "surface": staticmethod(surface)}
    cls = type(f"Policy_{kind}", (), namespace)
    return dataclass(frozen=True, config=STRICT)(cls)


def designed(scenario, pose) -> np.ndarray:
    """The observation the policy is checked on before the suite starts: that of ``scenario``
    (the first task's) at ``t = 0`` from ``pose`` (its first pose, ``(x, y, theta)``), the
    measured pose the true one."""
    from etsmc.plant import posture_error

    gym = _gym()
    ref = np.asarray(scenario.reference.sample(np.zeros(1)), dtype=np.float64)[0]
    E = posture_error(tuple(float(v) for v in pose), tuple(ref))
    return gym.observation(E, 0.0, ref, (0.0, 0.0))


def check(spec: str, policy: Callable, obs: np.ndarray) -> None:
    """Call ``policy`` on ``obs``: a one-line :class:`BenchError` naming the policy if it raises
    or its action is not 2 finite numbers."""
    gym = _gym()
    try:
        out = policy(obs.copy())
    except Exception as exc:  # someone's policy failing is reported, not raised
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise BenchError(f"--controller {spec}: the policy raised {type(exc).__name__} on the "
                         f"first observation of the suite: {first}") from None
    try:
        arguments.vector(out, 2, f"--controller {spec}", key="the policy's action",
                         labels=gym.ACTION_LABELS)
    except arguments.ArgumentError as exc:
        raise BenchError(f"{exc} (etsmc/Tracking-v0's action is (v, omega); checked on the "
                         "first observation of the suite)") from None


__all__ = ["L", "X", "check", "component", "designed", "kind_of"]
