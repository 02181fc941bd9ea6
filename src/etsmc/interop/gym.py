"""Gymnasium adapter: the environment ``etsmc/Tracking-v0`` and the article's controller as a
policy (``pip install 'etsmc[gym]'``).

Registration: importing this module registers the environment (:func:`register`), and so does
``gym.make("etsmc.interop.gym:etsmc/Tracking-v0")`` (Gymnasium imports the module named before
the colon). :func:`register` is also the package's ``gymnasium.envs`` entry point
(``pyproject.toml``), which the plugin loader of Gymnasium 0.26-0.29 ran on ``import
gymnasium``; Gymnasium 1.0 removed that loader, so with the Gymnasium 1.x this package requires
the entry point is declared but not run by Gymnasium itself.

Environment (:class:`TrackingEnv`, any scenario as the ``scenario`` argument of ``gym.make``):

- **observation** (13 ``float64``): the posture error ``E = (E_x, E_y, E_theta)`` (2.2) of the
  pose the scenario's sensor measures (the exact pose with the default ideal sensor; a noisy
  sensor's noise is drawn anew for each episode from the generator ``reset(seed=)`` seeds, as a
  run of that seed would draw it, :mod:`etsmc.randomness`), the time ``t`` and the reference row
  at ``t`` (7 values,
  :data:`etsmc.reference.REF_COLUMNS`), the last command ``(v, omega)`` (zeros before the first);
- **action**: ``(v, omega)`` in ``[-v_max, v_max] x [-omega_max, omega_max]`` (the scenario's
  actuator limits when it has them, else the arguments; an action outside is clipped), held over
  one period ``simulation.dt`` on the scenario's plant (kinematic (2.1) or dynamic, with the
  scenario's disturbance (2.4)), by the engine's plant kernel;
- **reward** of a step: ``-((|E_x| + |E_y|) + effort_weight ||(v, omega)||) dt
  - transmission_cost * sent``, with ``E`` the true error at the start of the step and ``sent`` 1
  when the action differs from the previous one (a new command transmitted; the first always
  is). An episode's
  return is then minus the integral of ``|E_x| + |E_y|``, minus ``effort_weight`` times the
  control energy (4.9), minus ``transmission_cost`` per transmission;
- **episode**: ``round(duration / dt)`` steps (truncated after them), terminated early when
  ``|E_x|`` or ``|E_y|`` exceeds ``simulation.max_error`` or a value is not finite;
- **order** (Gymnasium's rules, as its ``OrderEnforcing`` wrapper states them): ``step`` before
  the first ``reset``, or after a step that returned ``terminated`` or ``truncated``, raises
  :class:`gymnasium.error.ResetNeeded`; a bad action (not 2 finite numbers) raises
  ``ValueError`` naming ``action``, and the environment is then unchanged;
- **rendering** (``render_mode``): ``"rgb_array"``, ``render()`` returns the plane as an RGB
  image (``(480, 480, 3)`` ``uint8``: the reference path, the reference point, the robot as a
  triangle pointing along its heading, its trail, the time and the error); ``"human"``, the same
  picture in a matplotlib window, redrawn at every ``reset`` and ``step`` (where matplotlib has
  an interactive backend, i.e. a display; refused otherwise);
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
    from gymnasium.error import ResetNeeded
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError("etsmc.interop.gym needs Gymnasium: pip install 'etsmc[gym]'") from exc

from etsmc import arguments
from etsmc.components.contract import Context
from etsmc.dispatch import KC
from etsmc.engine import disturbance_table, drivers
from etsmc.online import Tracker
from etsmc.plant import posture_error
from etsmc.reference import REF_COLUMNS
from etsmc.simulate import build_loop

ENV_ID = "etsmc/Tracking-v0"
OBS_SIZE = 13
I_E, I_T, I_REF, I_V = 0, 3, 4, 11  # offsets in the observation
OBS_LABELS = ("E_x", "E_y", "E_theta", "t", *REF_COLUMNS, "v", "omega")
"""Names of the observation's entries (at the offsets ``I_E``, ``I_T``, ``I_REF``, ``I_V``)."""
ACTION_LABELS = ("v", "omega")
RENDER_PIXELS = 480
"""Width and height of a rendered frame."""
V_MAX, OMEGA_MAX = 8.0, 4.0
"""The action's bounds (m/s, rad/s) for a scenario whose actuator has none."""


def observation(E, t: float, ref, last) -> np.ndarray:
    """The observation (``OBS_SIZE`` ``float64``, labels :data:`OBS_LABELS`): the posture error
    ``E`` (2.2) of the measured pose (3), the time ``t`` (s), the reference row ``ref`` at ``t``
    (7, :data:`etsmc.reference.REF_COLUMNS`) and the last command ``last = (v, omega)`` (zeros
    before the first). The one definition: the environment's, and that of a policy entered in
    ``etsmc bench`` (:mod:`etsmc.bench.policy`)."""
    out = np.empty(OBS_SIZE, dtype=np.float64)
    out[I_E:I_E + 3] = E
    out[I_T] = t
    out[I_REF:I_V] = ref
    out[I_V:I_V + 2] = last
    return out


def observation_space() -> spaces.Box:
    """The observation space: ``OBS_SIZE`` unbounded ``float64``."""
    return spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float64)


def action_space(scenario, v_max: float = V_MAX, omega_max: float = OMEGA_MAX) -> spaces.Box:
    """The action space of ``scenario``: ``(v, omega)`` in ``[-v_max, v_max] x [-omega_max,
    omega_max]``, the scenario's actuator limits where it has them (m/s, rad/s), else the
    arguments."""
    act = getattr(scenario, "actuator", None)
    high = np.array([getattr(act, "v_max", None) or v_max,
                     getattr(act, "omega_max", None) or omega_max], dtype=np.float64)
    return spaces.Box(-high, high, dtype=np.float64)


class TrackingEnv(gym.Env):
    """Trajectory tracking of a scenario's reference (module docstring)."""

    metadata: ClassVar[dict] = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    """An instance's ``render_modes`` list ``"human"`` only where a display exists (so that
    ``check_env``, which makes the environment in each listed mode, passes on a headless
    machine); its ``render_fps`` is its scenario's rate, one frame per step (capped at 60)."""

    def __init__(self, scenario="exp1_case1", v_max: float = V_MAX, omega_max: float = OMEGA_MAX,
                 effort_weight: float = 0.0, transmission_cost: float = 0.0,
                 start_spread: float = 0.0, render_mode: str | None = None):
        sc = arguments.scenario(scenario)
        if sc.plant.kind == "mujoco":
            raise ValueError("scenario: plant.kind = 'mujoco' is not supported by the "
                             "environment; use 'kinematic' or 'dynamic'")
        v_max, omega_max = (arguments.number(val, name, gt=0.0) for name, val in
                            (("v_max", v_max), ("omega_max", omega_max)))
        effort_weight, transmission_cost, start_spread = (
            arguments.number(val, name, ge=0.0) for name, val in
            (("effort_weight", effort_weight), ("transmission_cost", transmission_cost),
             ("start_spread", start_spread)))
        self.render_mode = arguments.choice(render_mode, "render_mode",
                                            (None, *self.metadata["render_modes"]))
        if render_mode == "human" and not _display():
            import matplotlib

            raise ValueError(f"render_mode: 'human' needs a display, and matplotlib's backend "
                             f"{matplotlib.get_backend()!r} draws none (set MPLBACKEND to an "
                             "interactive one, e.g. TkAgg or QtAgg, before matplotlib is first "
                             "imported), or use 'rgb_array'")
        self.scenario = sc
        self._lp = lp = build_loop(sc)
        self._dist = disturbance_table(lp)
        self._drv = drivers(*lp.components())
        self._code = int(lp.kernel_codes()[KC.plant_step])
        self._scratch = np.empty((len(lp.tableau.b), 5))
        self.action_space = action_space(sc, v_max, omega_max)
        self.observation_space = observation_space()
        self.effort_weight, self.transmission_cost = float(effort_weight), float(transmission_cost)
        self.start_spread = float(start_spread)
        self._x = lp.plant_state()
        self._sensor_code = int(lp.kernel_codes()[KC.sensor_measure])
        self._noise, self._ws = lp.noise, lp.sensor_w0.copy()
        self._k = 0
        self._last = np.zeros(2)
        self._ended: str | None = "no episode has started"
        """Why ``step`` needs a ``reset`` first, or ``None`` during an episode."""
        self._trail: list[tuple[float, float]] = []
        self._view = None  # the figure of render(), made at the first call
        self.metadata = {"render_modes": (["human"] if _display() else []) + ["rgb_array"],
                         "render_fps": min(60, max(1, round(1 / lp.dt)))}

    def _true_error(self) -> tuple:
        return posture_error((self._x[0], self._x[1], self._x[2]), self._lp.ref[self._k])

    def _obs(self) -> np.ndarray:
        """The observation at step ``k``: the posture error of the pose the scenario's sensor
        measures (its noise for this episode's seed, its quantisation and rate)."""
        lp, k = self._lp, self._k
        r = lp.ref[k]
        q = (float(self._x[0]), float(self._x[1]), float(self._x[2]))
        if self._sensor_code >= 0:
            j = k if self._noise.shape[0] > 1 else 0
            q = self._drv.sensor_measure(self._sensor_code, lp.sensor_p, self._ws, k, q,
                               tuple(self._noise[j].tolist()))
        return observation(posture_error(q, r), k * lp.dt, r, self._last)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options is not None and not isinstance(options, dict):
            arguments.fail("options", "a dict or None", options)
        sc, options = self.scenario, options or {}
        if "initial_pose" in options:
            q0 = np.array(arguments.vector(options["initial_pose"], 3, "options",
                                           key="initial_pose", labels=("x", "y", "theta")))
        super().reset(seed=seed)
        if "initial_pose" not in options:
            q0 = np.array(sc.robot.initial_pose, dtype=np.float64)
            if self.start_spread > 0.0:
                q0 = q0 + self.np_random.uniform(-self.start_spread, self.start_spread, 3)
        ctx = Context.of(sc, q0=q0)
        self._x = np.array(sc.plant.initial_state(ctx), dtype=np.float64)
        # the episode's run seed, from the generator reset(seed=) seeded: the sensor's noise
        self._noise = np.ascontiguousarray(sc.sensor.noise_table(
            self._lp.n_steps + 1, int(self.np_random.integers(0, 2**53))), dtype=np.float64)
        self._ws = np.array(sc.sensor.initial_state(ctx), dtype=np.float64)
        self._k = 0
        self._last = np.zeros(2)
        self._ended = None
        self._trail = [(float(self._x[0]), float(self._x[1]))]
        if self.render_mode == "human":
            self.render()
        return self._obs(), {"t": 0.0, "pose": self._x[:3].copy()}

    def step(self, action):
        if self._ended is not None:
            raise ResetNeeded(f"step: {self._ended}; call reset() before step()")
        lp = self._lp
        a = np.clip(arguments.vector(action, 2, "action", labels=ACTION_LABELS),
                    self.action_space.low, self.action_space.high)
        E0 = self._true_error()
        sent = self._k == 0 or not np.array_equal(a, self._last)
        reward = -((abs(E0[0]) + abs(E0[1])) + self.effort_weight * math.hypot(a[0], a[1])) \
            * lp.dt - self.transmission_cost * float(sent)
        self._drv.plant_step(self._code, lp.plant_p, self._x, (float(a[0]), float(a[1])), lp.dt,
                   lp.tableau.a, lp.tableau.b, self._dist, self._k, self._scratch)
        self._k += 1
        self._last = a
        obs = self._obs()
        E = self._true_error()
        terminated = bool(not np.all(np.isfinite(obs)) or not np.all(np.isfinite(E)) or
                          max(abs(E[0]), abs(E[1])) > lp.max_error)
        truncated = self._k >= lp.n_steps
        t = self._k * lp.dt
        if terminated:
            self._ended = (f"the episode terminated at t = {t:g} s (|E_x| or |E_y| above "
                           f"max_error = {lp.max_error:g} m, or a non-finite value)")
        elif truncated:
            self._ended = f"the episode was truncated after {self._k} steps (t = {t:g} s)"
        if self.render_mode is not None:
            self._trail.append((float(self._x[0]), float(self._x[1])))
        if self.render_mode == "human":
            self.render()
        info = {"t": t, "pose": self._x[:3].copy(), "sent": sent}
        return obs, float(reward), terminated, truncated, info

    def render(self):
        """The current state as an RGB image (``render_mode="rgb_array"``: an array of shape
        ``(RENDER_PIXELS, RENDER_PIXELS, 3)``, ``uint8``), or drawn in a window (``"human"``:
        returns ``None``); without a render mode, ``None`` with Gymnasium's warning."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode: pass render_mode='rgb_array' "
                            "or 'human' to the environment (gym.make(..., render_mode=...))")
            return None
        if self._view is None:
            self._view = _View(self._lp.ref[:, :2], self.render_mode == "human")
        r = self._lp.ref[min(self._k, len(self._lp.ref) - 1)]
        obs = self._obs()
        self._view.draw(self._x[:3], r, self._trail, self._k * self._lp.dt, obs[I_E:I_E + 3])
        if self.render_mode == "human":
            self._view.show(1.0 / self.metadata["render_fps"])
            return None
        return self._view.frame()

    def close(self):
        """Close the render window or figure, if one was made."""
        if self._view is not None:
            self._view.close()
            self._view = None


def _display() -> bool:
    """Whether matplotlib's backend draws on a display (an interactive backend)."""
    import matplotlib

    name = matplotlib.get_backend().lower()
    return name not in {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"} \
        and "inline" not in name  # Jupyter's inline backend draws images, not windows


class _View:
    """The environment's picture: the reference path, the reference point, the robot as a
    triangle pointing along its heading, its trail, the time and the error. ``window`` draws it
    in a pyplot window; otherwise on an off-screen Agg canvas (no pyplot, no global state)."""

    def __init__(self, path_xy: np.ndarray, window: bool):
        size = RENDER_PIXELS / 100.0
        if window:
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=(size, size), dpi=100)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(size, size), dpi=100)
            FigureCanvasAgg(self.fig)
        self.window = window
        ax = self.ax = self.fig.add_axes((0.1, 0.08, 0.86, 0.84))
        finite = path_xy[np.isfinite(path_xy).all(axis=1)]
        ax.plot(finite[:, 0], finite[:, 1], color="0.5", ls="--", lw=1.0, label="reference path")
        self.trail, = ax.plot([], [], color="#0072B2", lw=1.5, alpha=0.8, label="trail")
        self.ref, = ax.plot([], [], "x", color="k", ms=8, mew=2, label="reference point")
        self.robot, = ax.plot([], [], ls="", color="#0072B2", ms=14, mec="k", label="robot")
        self.text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9,
                            family="monospace")
        lo, hi = finite.min(axis=0), finite.max(axis=0)
        pad = 0.1 * float(max(hi - lo)) or 1.0
        self.box = (lo - pad, hi + pad)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")

    def draw(self, pose, ref_row, trail, t: float, E) -> None:
        x, y, theta = (float(v) for v in pose)
        xy = np.array(trail) if trail else np.empty((0, 2))
        self.trail.set_data(xy[:, 0], xy[:, 1])
        self.ref.set_data([ref_row[0]], [ref_row[1]])
        # marker (3, 0, a): a triangle pointing up, turned by a degrees counter-clockwise
        self.robot.set_data([x], [y])
        self.robot.set_marker((3, 0, math.degrees(theta) - 90.0) if math.isfinite(theta) else "o")
        lo, hi = self.box
        if math.isfinite(x) and math.isfinite(y):  # keep the robot in view when it leaves
            lo, hi = np.minimum(lo, (x, y)), np.maximum(hi, (x, y))
        self.ax.set_xlim(lo[0], hi[0])
        self.ax.set_ylim(lo[1], hi[1])
        self.text.set_text(f"t = {t:7.2f} s\nE_x = {E[0]: .3g} m\nE_y = {E[1]: .3g} m")

    def frame(self) -> np.ndarray:
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()

    def show(self, pause: float) -> None:
        import matplotlib.pyplot as plt

        self.fig.canvas.draw_idle()
        plt.pause(pause)

    def close(self) -> None:
        if self.window:
            import matplotlib.pyplot as plt

            plt.close(self.fig)


class TrackerPolicy:
    """A scenario's controller (with its observer and trigger) as a Gymnasium policy:
    ``action = policy(observation)`` (module docstring)."""

    def __init__(self, scenario="exp1_case1"):
        self.tracker = Tracker.from_scenario(arguments.scenario(scenario))
        self._t = math.inf

    def __call__(self, obs) -> np.ndarray:
        """The action for observation ``obs`` (13 finite numbers; ``ValueError`` naming ``obs``
        and the entry otherwise, the policy then unchanged)."""
        obs = np.array(arguments.vector(obs, OBS_SIZE, "obs", labels=OBS_LABELS))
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
    """Register ``etsmc/Tracking-v0`` with Gymnasium (done on import; idempotent). The
    package's ``gymnasium.envs`` entry point (module docstring): a plugin loader runs it inside
    ``gymnasium.envs.registration.namespace("etsmc")``, which gives the same id."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="etsmc.interop.gym:TrackingEnv")


register()
