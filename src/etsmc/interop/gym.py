"""Gymnasium adapter: the environment ``etsmc/Tracking-v0`` and the article's controller as a
policy (``pip install 'etsmc[gym]'``). Importing this module registers the environment.

Environment (:class:`TrackingEnv`, any scenario as the ``scenario`` argument of ``gym.make``):

- **observation** (13 ``float64``): the posture error ``E = (E_x, E_y, E_theta)`` (2.2) of the
  robot's pose, the time ``t`` and the reference row at ``t`` (7 values,
  :data:`etsmc.reference.REF_COLUMNS`), the last command ``(v, omega)`` (zeros before the first);
- **action**: ``(v, omega)`` in ``[-v_max, v_max] x [-omega_max, omega_max]`` (the scenario's
  actuator limits when it has them, else the arguments; an action outside is clipped), held over
  one period ``simulation.dt`` on the scenario's plant (kinematic (2.1) or dynamic, with the
  scenario's disturbance (2.4)), by the engine's plant kernel;
- **reward** of a step: ``-((|E_x| + |E_y|) + effort_weight ||(v, omega)||) dt
  - transmission_cost * sent``, with ``E`` at the start of the step and ``sent`` 1 when the action
  differs from the previous one (a new command transmitted; the first always is). An episode's
  return is then minus the integral of ``|E_x| + |E_y|``, minus ``effort_weight`` times the
  control energy (4.9), minus ``transmission_cost`` per transmission;
- **episode**: ``round(duration / dt)`` steps (truncated after them), terminated early when
  ``|E_x|`` or ``|E_y|`` exceeds ``simulation.max_error`` or a value is not finite;
- **randomness**: only the start, the scenario's initial pose plus a uniform offset in
  ``[-start_spread, start_spread]`` on each of ``x, y`` (m) and ``theta`` (rad), from the
  generator seeded by ``reset(seed=)``; ``reset(options={"initial_pose": (x, y, theta)})`` sets
  the start instead.

Policy (:class:`TrackerPolicy`): a scenario's controller, observer and trigger as a function of
the observation, through :class:`etsmc.online.Tracker`, so that etsmc's baselines run inside any
Gymnasium evaluation script. It recovers the pose from ``E`` and the reference row (the inverse
of (2.2)) and restarts its tracker when the time in the observation goes back (a new episode).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError("etsmc.interop.gym needs Gymnasium: pip install 'etsmc[gym]'") from exc

from etsmc.dispatch import plant_step
from etsmc.engine import disturbance_table
from etsmc.online import Tracker
from etsmc.plant import posture_error
from etsmc.simulate import build_loop

ENV_ID = "etsmc/Tracking-v0"
OBS_SIZE = 13
I_E, I_T, I_REF, I_V = 0, 3, 4, 11  # offsets in the observation


def _scenario(scenario):
    if hasattr(scenario, "simulation"):
        return scenario
    from etsmc.config import load_scenario

    return load_scenario(scenario)


class TrackingEnv(gym.Env):
    """Trajectory tracking of a scenario's reference (module docstring)."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, scenario="exp1_case1", v_max: float = 8.0, omega_max: float = 4.0,
                 effort_weight: float = 0.0, transmission_cost: float = 0.0,
                 start_spread: float = 0.0):
        sc = _scenario(scenario)
        if sc.plant.kind == "mujoco":
            raise ValueError("scenario: plant.kind = 'mujoco' is not supported by the "
                             "environment; use 'kinematic' or 'dynamic'")
        for name, val in (("v_max", v_max), ("omega_max", omega_max)):
            if not (math.isfinite(val) and val > 0.0):
                raise ValueError(f"{name}: expected a positive finite limit, got {val!r}")
        for name, val in (("effort_weight", effort_weight),
                          ("transmission_cost", transmission_cost),
                          ("start_spread", start_spread)):
            if not (math.isfinite(val) and val >= 0.0):
                raise ValueError(f"{name}: expected a finite value >= 0, got {val!r}")
        self.scenario = sc
        self._lp = lp = build_loop(sc)
        self._dist = disturbance_table(lp)
        self._code = int(lp.kernel_codes()[7])
        self._scratch = np.empty((len(lp.tableau.b), 5))
        act = sc.actuator
        v_max = getattr(act, "v_max", None) or v_max
        omega_max = getattr(act, "omega_max", None) or omega_max
        high = np.array([v_max, omega_max], dtype=np.float64)
        self.action_space = spaces.Box(-high, high, dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float64)
        self.effort_weight, self.transmission_cost = float(effort_weight), float(transmission_cost)
        self.start_spread = float(start_spread)
        self._x = lp.plant_state()
        self._k = 0
        self._last = np.zeros(2)

    def _obs(self) -> np.ndarray:
        r = self._lp.ref[self._k]
        E = posture_error((self._x[0], self._x[1], self._x[2]), r)
        return np.concatenate([E, [self._k * self._lp.dt], r, self._last]).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        sc, options = self.scenario, options or {}
        if "initial_pose" in options:
            q0 = np.array(options["initial_pose"], dtype=np.float64)
            if q0.shape != (3,) or not np.all(np.isfinite(q0)):
                raise ValueError(f"options: initial_pose must be 3 finite numbers, got "
                                 f"{options['initial_pose']!r}")
        else:
            q0 = np.array(sc.robot.initial_pose, dtype=np.float64)
            if self.start_spread > 0.0:
                q0 = q0 + self.np_random.uniform(-self.start_spread, self.start_spread, 3)
        self._x = np.array(sc.plant.initial_state(q0, sc.robot.initial_velocity),
                           dtype=np.float64)
        self._k = 0
        self._last = np.zeros(2)
        return self._obs(), {"t": 0.0, "pose": self._x[:3].copy()}

    def step(self, action):
        lp = self._lp
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(2), self.action_space.low,
                    self.action_space.high)
        obs0 = self._obs()
        sent = self._k == 0 or not np.array_equal(a, self._last)
        reward = -((abs(obs0[0]) + abs(obs0[1])) + self.effort_weight * math.hypot(a[0], a[1])) \
            * lp.dt - self.transmission_cost * float(sent)
        plant_step(self._code, lp.plant_p, self._x, (float(a[0]), float(a[1])), lp.dt,
                   lp.tableau.a, lp.tableau.b, self._dist, self._k, self._scratch)
        self._k += 1
        self._last = a
        obs = self._obs()
        E = obs[:3]
        terminated = bool(not np.all(np.isfinite(obs)) or
                          max(abs(E[0]), abs(E[1])) > lp.max_error)
        truncated = self._k >= lp.n_steps
        info = {"t": self._k * lp.dt, "pose": self._x[:3].copy(), "sent": sent}
        return obs, float(reward), terminated, truncated, info


class TrackerPolicy:
    """A scenario's controller (with its observer and trigger) as a Gymnasium policy:
    ``action = policy(observation)`` (module docstring)."""

    def __init__(self, scenario="exp1_case1"):
        self.tracker = Tracker.from_scenario(_scenario(scenario))
        self._t = math.inf

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.shape != (OBS_SIZE,):
            raise ValueError(f"obs: expected shape ({OBS_SIZE},), got shape {obs.shape}")
        t, ref = float(obs[I_T]), obs[I_REF:I_V]
        if t <= self._t and self.tracker.steps:
            self.tracker.reset()
        self._t = t
        # the pose from the error: the inverse of (2.2), E = R(theta) (q_r - q)
        theta = ref[2] - obs[I_E + 2]
        c, s = math.cos(theta), math.sin(theta)
        pose = (ref[0] - (c * obs[I_E] - s * obs[I_E + 1]),
                ref[1] - (s * obs[I_E] + c * obs[I_E + 1]), theta)
        cmd = self.tracker.step(t, pose, ref)
        return np.array([cmd.v, cmd.omega])


def register() -> None:
    """Register ``etsmc/Tracking-v0`` with Gymnasium (done on import; idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="etsmc.interop.gym:TrackingEnv")


register()
