"""The online controller: one measurement in, one command out, as a robot runs it.

:class:`Tracker` is the engine's third driver (``docs/online.md``): each :meth:`Tracker.step`
is one instant of the loop of :mod:`etsmc.engine`, i.e. one call of
:func:`etsmc.engine.control_step` (sensor, error (2.2), observer estimate, trigger, controller
with zero-order hold and delay line, actuator, status checks) followed by the observer's
``commit`` (:func:`etsmc.dispatch.observer_commit`) and the swap of its two state buffers, exactly
what :func:`etsmc.engine.run_stepped` does between two plant steps. No equation and no part of the
order of operations is written here a second time: the tracker owns time, the robot owns the
plant.

The state of a tracker is plain data (:meth:`Tracker.state`, JSON-serialisable) so that a robot
can restart without losing its observer (:meth:`Tracker.restore`).

For a loop whose sensor side (trigger) and actuator side (controller, hold) run on two
computers, :class:`SensorSide` and :class:`ActuatorSide` compose the same kernels around a
:class:`Packet`; the single-computer :class:`Tracker` is the reference they are tested against
(``tests/test_online.py``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import struct
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from etsmc import arguments
from etsmc._kernel import python_function
from etsmc.arguments import ArgumentError
from etsmc.components.contract import Context
from etsmc.dispatch import KC
from etsmc.engine import (
    CODE_BOUND,
    CODE_NONFINITE,
    CODE_OK,
    CODE_SINGULAR,
    LOGS,
    MEMORY,
    drivers,
)
from etsmc.plant import posture_error

STATE_FORMAT = "etsmc.online.Tracker/1"
"""The ``format`` key of :meth:`Tracker.state`."""
GRID_TOL = 1e-9
"""A time within ``GRID_TOL * dt`` of ``j dt`` reads row ``j`` of a scenario's reference table."""
_ZERO2 = (0.0, 0.0)
_ZERO3 = (0.0, 0.0, 0.0)


class Command(NamedTuple):
    """What :meth:`Tracker.step` returns for one instant."""

    v: float
    """Applied linear velocity, m/s (after the hold and the actuator)."""
    omega: float
    """Applied angular velocity, rad/s."""
    sent: bool
    """Whether the trigger transmitted a new sample at this instant (an event)."""
    s: tuple[float, float]
    """The controller's sliding variable (at the sample on an event, at the current measurement
    between events)."""
    d_hat: tuple[float, float]
    """The observer's disturbance estimate."""
    E: tuple[float, float, float]
    """The measured posture error (2.2) the loop used."""
    lost: bool
    """Whether the sample sent now was lost on the (simulated) channel."""
    warning: str | None
    """``None``, or one line: divergence, a singular controller, an irregular period, ..."""


@dataclass(frozen=True)
class Parts:
    """One configuration, packed once: kernel codes, parameters, components, channel."""

    dt: float
    kc: np.ndarray
    params: tuple
    surface: Any
    controller: Any
    observer: Any
    trigger: Any
    sensor: Any
    actuator: Any
    delay: int = 0
    max_error: float = math.inf
    ref: np.ndarray | None = None
    """Reference table on the grid ``j dt`` (``(n + 1, 7)``), or ``None``."""
    reference: Any = None
    """A reference with ``sample(t)`` for times off the grid or past the table, or ``None``."""
    noise: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    lost: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.bool_))
    fingerprint: str = ""
    """A hash of the configuration (not of the random draws, which follow ``seed``)."""
    seed: int = 0
    """The seed ``noise`` and ``lost`` were drawn with (:mod:`etsmc.randomness`)."""
    scenario: Any = None
    """The scenario the parts were packed from (draws for another seed come from it)."""
    velocity0: tuple[float, float] = (0.0, 0.0)
    """The robot's body velocity at the first step (``robot.initial_velocity``): the
    actuator's acceleration limits act against it."""

    def components(self) -> tuple:
        """The tracker's component records (the robot is the plant)."""
        return (self.controller, self.observer, self.trigger, self.sensor, self.actuator)

    def with_seed(self, seed: int) -> Parts:
        """The same parts with the random draws of a run of seed ``seed``: the scenario's sensor
        noise and channel losses over its horizon (:func:`etsmc.simulate.build_loop`)."""
        if self.scenario is None:
            return dataclasses.replace(self, seed=int(seed))
        from etsmc.simulate import lost_mask, n_steps

        n = n_steps(self.scenario) + 1
        noise = np.ascontiguousarray(self.scenario.sensor.noise_table(n, seed), dtype=np.float64)
        return dataclasses.replace(self, seed=int(seed), noise=noise,
                                   lost=lost_mask(self.scenario, n, seed))

    @classmethod
    def from_scenario(cls, scenario) -> Parts:
        """Pack ``scenario`` with :func:`etsmc.simulate.build_loop` (its plant is ignored: the
        robot is the plant)."""
        from etsmc.simulate import build_loop

        lp = build_loop(scenario)
        return cls._make(lp.dt, lp.kernel_codes(), scenario.surface, lp.controller, lp.observer,
                         lp.trigger, lp.sensor, lp.actuator, delay=int(lp.delay),
                         max_error=float(lp.max_error), ref=lp.ref, reference=scenario.reference,
                         noise=lp.noise, lost=lp.lost, seed=lp.seed, scenario=scenario,
                         velocity0=tuple(scenario.robot.initial_velocity))

    @classmethod
    def _make(cls, dt, kc, surface, controller, observer, trigger, sensor, actuator, **kw):
        from etsmc.dispatch import codes
        from etsmc.simulate import n_steps

        kc = np.array(codes(controller, observer, trigger, sensor, actuator, None), dtype=np.int64) \
            if kc is None else np.asarray(kc, dtype=np.int64)
        sc = kw.get("scenario")
        ctx = Context(dt=float(dt), n_steps=n_steps(sc) if sc is not None else 0, surface=surface,
                      scenario=sc)
        from etsmc.components.contract import packed

        params = tuple(packed(c, ctx) for c in (sensor, controller, observer, trigger,
                                                actuator))
        h = hashlib.sha256(repr((float(dt), kc.tolist(), kw.get("delay", 0),
                                 kw.get("max_error", math.inf))).encode())
        for a in (*params, kw.get("ref")):
            if a is not None:
                h.update(np.ascontiguousarray(a).tobytes())
        if kw.get("scenario") is not None:  # the random stages' configuration (not their draws)
            sc = kw["scenario"]
            h.update(repr((sc.sensor, sc.channel, n_steps(sc))).encode())
        kw = {k: v for k, v in kw.items() if v is not None}
        return cls(dt=float(dt), kc=kc, params=params, surface=surface, controller=controller,
                   observer=observer, trigger=trigger, sensor=sensor, actuator=actuator,
                   fingerprint=h.hexdigest()[:16], **kw)

    def initial_states(self, q: tuple, r: tuple) -> tuple:
        """``(sensor w, controller x, observer z, trigger w, actuator w)`` at the first pose
        ``q`` with reference row ``r`` (a robot starts where it is). The observer and the
        controller start from the error the sensor measures there (its noise and quantisation
        at the first step), as :func:`etsmc.simulate.simulate`'s do."""
        f64 = lambda a: np.array(a, dtype=np.float64)
        ctx = Context(dt=self.dt, n_steps=len(self.lost), surface=self.surface,
                      q0=np.array(q, dtype=np.float64), ref0=np.array(r, dtype=np.float64),
                      velocity0=self.velocity0, seed=self.seed, scenario=self.scenario)
        ws = f64(self.sensor.initial_state(ctx))
        noise0 = tuple(self.noise[0].tolist())
        qm = python_function(self.sensor.measure)(self.params[0], ws.copy(), 0, tuple(q), noise0)
        ctx = dataclasses.replace(ctx, E0=np.array(posture_error(tuple(qm), r)))
        return (ws, *(f64(c.initial_state(ctx)) for c in (self.controller, self.observer,
                                                           self.trigger, self.actuator)))

    def ref_row(self, t: float, ref) -> tuple:
        """The reference row at ``t``: ``ref`` when given (7 values,
        :data:`etsmc.reference.REF_COLUMNS`), else the scenario's table on its grid, else its
        reference sampled at ``t``."""
        if ref is not None:
            return _vector(ref, 7, "ref")
        if self.ref is not None:
            j = int(round(t / self.dt))
            if 0 <= j < len(self.ref) and abs(t - j * self.dt) <= GRID_TOL * self.dt:
                return tuple(self.ref[j].tolist())
        if self.reference is None:
            raise ValueError("ref: this tracker has no reference of its own; pass ref (the 7 "
                             "values x_r, y_r, theta_r, v_r, omega_r, v_r_dot, omega_r_dot)")
        end = float(self.reference.end_time)
        if t > end * (1.0 + 1e-12):
            raise ValueError(f"t: {t:.6g} s is past the end of the reference ({end:.6g} s); "
                             "pass ref")
        return tuple(self.reference.sample(np.array([t]))[0].tolist())


def _vector(x, n: int, name: str) -> tuple:
    """``x`` as a tuple of ``n`` finite floats, or a one-line ``ValueError`` naming ``name``
    (:func:`etsmc.arguments.vector`)."""
    return arguments.vector(x, n, name)


def _inputs(parts, t_prev: float, t, pose, ref):
    """``(t, pose, reference row)`` of one measurement, checked: a finite time after
    ``t_prev``, a finite pose of three numbers, a valid reference row (errors name the
    argument)."""
    t = _time(t)
    if t <= t_prev:
        raise ArgumentError(f"t: {t!r} s does not follow the previous step's {t_prev!r} s")
    return t, _vector(pose, 3, "pose"), parts.ref_row(t, ref)


def _seed(seed, name: str = "seed", key: str | None = None) -> int:
    """``seed`` as a run seed (an integer in ``[0, 2**63)``, :mod:`etsmc.randomness`), or a
    one-line ``ValueError`` naming ``name``."""
    return arguments.integer(seed, name, ge=0, le=2**63 - 1, key=key)


def _time(t, name: str = "t") -> float:
    """``t`` as a finite time in seconds, or a one-line ``ValueError`` naming ``name``."""
    if type(t) is float and t - t == 0.0:  # a finite float, as a robot's clock gives: no call
        return t
    return arguments.number(t, name, unit="s")


def _enc(a) -> list:
    """Floats for JSON: non-finite values as the strings ``"nan"``, ``"inf"``, ``"-inf"``."""
    return [v if math.isfinite(v) else repr(v) for v in np.asarray(a, dtype=float).ravel().tolist()]


_ENCODED = ("nan", "inf", "-inf")
"""The strings :func:`_enc` writes for non-finite values."""


def _dec(v, n: int, name: str) -> np.ndarray:
    """Entry ``name`` of a :meth:`Tracker.state`: ``n`` numbers (non-finite ones as the strings
    of :func:`_enc`: a tracker keeps running past a divergence, so its memory may hold them)."""
    if isinstance(v, (list, tuple)):
        if len(v) != n:
            raise ArgumentError(f"state: {name} has {len(v)} values, this tracker's has {n}")
        v = [float(x) if isinstance(x, str) and x in _ENCODED else x for x in v]
    return np.array(arguments.array(v, "state", (n,), key=name))


def _flags(v, n: int, name: str, where: str) -> np.ndarray:
    """``n`` booleans of entry ``name`` of ``where`` (a state), as a ``bool`` array."""
    if not isinstance(v, (list, tuple)):
        arguments.fail(where, f"a list of {n} booleans", v, key=name)
    if len(v) != n:
        raise ArgumentError(f"{where}: {name} has {len(v)} values, this tracker's has {n}")
    return np.array([arguments.flag(b, where, key=name) for b in v], dtype=np.bool_)


_WARN = {
    CODE_NONFINITE: "non-finite value in the loop (pose, error, estimate or command)",
    CODE_BOUND: "|E_x| or |E_y| exceeds max_error = {max_error:g} m",
    CODE_SINGULAR: "controller returned a non-finite command from finite inputs (input matrix "
                   "singular): do not apply it",
}


class Tracker:
    """A stateful online tracker: :meth:`step` once per measurement.

    Build it with :meth:`from_scenario` or :meth:`from_components`. The component states are
    initialised at the first :meth:`step` from the pose and the reference row given there (a
    robot starts where it is; the scenario's ``robot.initial_pose`` is not used).

    ``dt`` is the control period: the observer integrates over it (forward Euler) and the
    scenario's rates (periodic trigger, sensor period, actuator rate limits, channel delay) are
    counted in steps of it; a measured interval that differs from it by more than half gives a
    warning. The tracker runs the scenario's sensor model on the ``pose`` it receives (a robot
    whose odometry is its measurement keeps the default ideal sensor), its actuator model (limits,
    faults) on the held command, and its simulated channel (``channel.loss``, ``delay_steps``;
    noise and loss are drawn, seeded, for the scenario's horizon and absent past it).
    """

    def __init__(self, parts: Parts):
        self.parts = parts
        self._drv = drivers(*parts.components())
        self._kc = parts.kc
        self._oc = int(parts.kc[KC.observer_commit])
        self._po = parts.params[2]
        self._logs = tuple(np.full((1, m), np.nan) for _, m in LOGS)
        self._flags = (np.zeros(1, dtype=np.bool_), np.zeros(1, dtype=np.bool_))
        self._rows = {name: arr[0] for (name, _), arr in zip(LOGS, self._logs, strict=True)}
        self._several = parts.noise.shape[0] > 1
        self.reset()

    # -- construction ------------------------------------------------------------------------

    @classmethod
    def from_scenario(cls, scenario) -> Tracker:
        """The tracker of ``scenario`` (a :class:`etsmc.Scenario` or the name or path of one):
        its components, control period ``simulation.dt``, reference, channel and
        ``simulation.max_error`` (reported as a warning, the tracker does not stop)."""
        return cls(Parts.from_scenario(arguments.scenario(scenario)))

    @classmethod
    def from_components(cls, dt: float, controller=None, observer=None, trigger=None, surface=None,
                        sensor=None, actuator=None, reference=None,
                        max_error: float = math.inf) -> Tracker:
        """A tracker from components, each a record or the table of its scenario section.

        Parameters
        ----------
        dt
            The control period, s.
        controller, observer, trigger, surface, sensor, actuator, reference
            Each a record of its kind (``ProposedController(k=2.0)``, any kind of
            :mod:`etsmc.references` for ``reference``) or, as plain data, the table that its
            section of a scenario file takes (``controller={"kind": "fsmc", "k1": 2.0}``;
            without ``kind``, the article's component), validated as a file's section is
            (:func:`etsmc.config.parse_section`). Left out: the article's defaults, that is the
            proposed controller, the adaptive observer, every-step triggering, the surface of
            Table 1, the ideal sensor and actuator, and no reference: then :meth:`step` needs
            ``ref``.
        max_error
            Bound on ``|E_x|`` and ``|E_y|`` beyond which a step warns, m.

        Raises
        ------
        ArgumentError
            One line naming the argument (``dt``, ``max_error``) or the key of a component
            (``Tracker.from_components: controller.k must satisfy k > 0, got -1``).
        """
        from etsmc.actuators import IdealActuator
        from etsmc.config import ScenarioError, parse_section
        from etsmc.controllers import ProposedController
        from etsmc.observers import AdaptiveObserver
        from etsmc.sensors import IdealSensor
        from etsmc.surface import SurfaceParams
        from etsmc.triggers import EveryStep

        dt = arguments.number(dt, "dt", gt=0.0, unit="s")
        max_error = arguments.number(max_error, "max_error", gt=0.0, allow_inf=True, unit="m")
        given = {"surface": surface, "controller": controller, "observer": observer,
                 "trigger": trigger, "sensor": sensor, "actuator": actuator,
                 "reference": reference}
        try:
            c = {name: parse_section(name, value, "Tracker.from_components")
                 for name, value in given.items() if value is not None}
        except ScenarioError as exc:
            raise ArgumentError(str(exc)) from None
        return cls(Parts._make(dt, None, c.get("surface") or SurfaceParams(),
                               c.get("controller") or ProposedController(),
                               c.get("observer") or AdaptiveObserver(),
                               c.get("trigger") or EveryStep(), c.get("sensor") or IdealSensor(),
                               c.get("actuator") or IdealActuator(),
                               reference=c.get("reference"), max_error=max_error))

    # -- the loop ----------------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> None:
        """Forget everything: the next :meth:`step` is the first instant. ``seed`` is the new
        run's seed (:mod:`etsmc.randomness`): the scenario's sensor noise and channel losses are
        drawn anew for it (by default the tracker keeps its seed, and so its draws)."""
        if seed is not None:
            seed = _seed(seed)
            if seed != self.parts.seed:
                self.parts = self.parts.with_seed(seed)
                self._several = self.parts.noise.shape[0] > 1
        self._k = 0
        self._t_prev = -math.inf
        self._mem = (0.0,) * MEMORY
        self._states = None  # (ws, x, z, w, wa), made at the first step
        self._z_next = None
        d = self.parts.delay
        self._pend = np.zeros((d + 1, 2))
        self._pend_flag = np.zeros(d + 1, dtype=np.bool_)
        self._past_horizon_told = False

    def step(self, t: float, pose, ref=None) -> Command:
        """One instant: the command to apply from time ``t`` (s) until the next step.

        Parameters
        ----------
        t
            The measurement's time, s; increasing from one call to the next.
        pose
            The robot's pose ``(x, y, theta)`` (m, m, rad), shape ``(3,)``.
        ref
            The reference row at ``t`` (7 values, :data:`etsmc.reference.REF_COLUMNS`); by
            default the tracker's own reference.

        Raises
        ------
        ValueError
            One line naming ``t``, ``pose`` or ``ref``; the tracker's state is then unchanged.
        """
        p = self.parts
        t, q, r_k = _inputs(p, self._t_prev, t, pose, ref)
        k = self._k
        warning = None
        if self._states is None:
            self._states = p.initial_states(q, r_k)
            self._z_next = np.empty_like(self._states[2])
        elif abs((t - self._t_prev) - p.dt) > 0.5 * p.dt:
            warning = (f"period {t - self._t_prev:.6g} s differs from dt = {p.dt:g} s by more "
                       "than half; the observer integrates over dt")
        lost_k = bool(k < len(p.lost) and p.lost[k])
        if self._several:
            if k < p.noise.shape[0]:
                noise_k = tuple(p.noise[k].tolist())
            else:
                noise_k = _ZERO3
                if not self._past_horizon_told:
                    self._past_horizon_told = True
                    warning = "past the scenario's horizon: no simulated sensor noise"
        else:
            noise_k = _ZERO3
        ws, x, z, w, wa = self._states
        z_next = self._z_next
        self._flags[1][0] = False
        mem, Va, Vo, code = self._drv.control_step(
            k, t, p.dt, q, r_k, _ZERO2, noise_k, lost_k, self._mem, self._kc, p.params,
            (ws, x, z, z_next, w, wa), p.delay, p.max_error, self._pend, self._pend_flag, 0,
            self._logs, self._flags, True)
        self._drv.observer_commit(self._oc, self._po, z_next, Vo, p.dt)
        self._states = (ws, x, z_next, w, wa)  # the two observer buffers, swapped
        self._z_next = z
        self._mem = mem
        self._k = k + 1
        self._t_prev = t
        if code != CODE_OK:
            warning = _WARN[int(code)].format(max_error=p.max_error)
        rows = self._rows
        s = rows["s"].tolist()
        dh = rows["d_hat"].tolist()
        E = rows["E_meas"].tolist()
        return Command(Va[0], Va[1], bool(self._flags[0][0]), (s[0], s[1]), (dh[0], dh[1]),
                       (E[0], E[1], E[2]), bool(self._flags[1][0]), warning)

    # -- persistence -------------------------------------------------------------------------

    @property
    def steps(self) -> int:
        """Number of instants stepped since the last :meth:`reset`."""
        return self._k

    def state(self) -> dict:
        """The tracker's state as JSON-serialisable data (``json.dumps`` it as it is)."""
        out = {"format": STATE_FORMAT, "config": self.parts.fingerprint, "seed": self.parts.seed,
               "k": self._k,
               "t_prev": None if self._k == 0 else self._t_prev, "mem": _enc(self._mem),
               "pend": _enc(self._pend), "pend_flag": [bool(b) for b in self._pend_flag],
               "past_horizon_told": self._past_horizon_told}
        if self._states is not None:
            for name, a in zip(_STATE_NAMES, self._states, strict=True):
                out[name] = _enc(a)
        return out

    def restore(self, state: dict) -> None:
        """Continue from ``state`` (of :meth:`state`, possibly through JSON).

        The whole state is checked before anything changes: its format, the configuration it
        was saved by (another scenario, other gains or step are refused), every entry's type and
        size, the step count ``k`` (an integer in ``[0, 2**53]``), the previous time (``null``
        before the first step, a finite time after it) and the flags (booleans). Raises
        ``ValueError``, one line naming ``state`` and the entry; the tracker is then unchanged.
        """
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            raise ArgumentError(f"state: not a tracker state (expected format {STATE_FORMAT!r})")
        if state.get("config") != self.parts.fingerprint:
            raise ArgumentError(f"state: saved by a tracker of another configuration "
                                f"({state.get('config')!r}, this one is "
                                f"{self.parts.fingerprint!r})")
        missing = [key for key in _STATE_KEYS if key not in state]
        if missing:
            raise ArgumentError(f"state: missing entry {missing[0]!r}")
        k = arguments.integer(state["k"], "state", key="k")
        if k == 0:
            if state["t_prev"] is not None:
                arguments.fail("state", "None (null) before the first step (k = 0)",
                               state["t_prev"], key="t_prev")
            t_prev = -math.inf
        else:
            t_prev = arguments.number(state["t_prev"], "state", key="t_prev", unit="s")
        mem = tuple(_dec(state["mem"], MEMORY, "mem").tolist())
        d = self.parts.delay
        pend = _dec(state["pend"], 2 * (d + 1), "pend").reshape(d + 1, 2)
        flags = _flags(state["pend_flag"], d + 1, "pend_flag", "state")
        told = arguments.flag(state.get("past_horizon_told", False), "state",
                              key="past_horizon_told")
        seed = _seed(state.get("seed", self.parts.seed), "state", key="seed")
        states = None
        if k > 0:
            missing = [n for n in _STATE_NAMES if n not in state]
            if missing:
                raise ArgumentError(f"state: missing entry {missing[0]!r} (k = {k} > 0)")
            states = tuple(_dec(state[n], m, n)
                           for n, m in zip(_STATE_NAMES, self._sizes(), strict=True))
        else:
            present = [n for n in _STATE_NAMES if n in state]
            if present:
                raise ArgumentError(f"state: entry {present[0]!r} present before the first "
                                    "step (k = 0)")
        if seed != self.parts.seed:
            self.parts = self.parts.with_seed(seed)
            self._several = self.parts.noise.shape[0] > 1
        self._k, self._t_prev, self._mem = k, t_prev, mem
        self._pend, self._pend_flag, self._past_horizon_told = pend, flags, told
        self._states = states
        self._z_next = None if states is None else np.empty_like(states[2])

    # -- the same state as one vector (for state-space tools such as python-control) ---------

    def _sizes(self) -> list[int]:
        states = self._states or self.parts.initial_states(_ZERO3, (0.0,) * 7)
        return [a.size for a in states]

    def state_vector(self) -> np.ndarray:
        """The state as one ``float64`` vector: ``[k, t_prev, memory (10), pend (2 (d + 1)),
        pend_flag (d + 1), sensor, controller, observer, trigger, actuator]``, zeros for
        ``t_prev`` and the component states before the first step (so that a fresh tracker's
        vector is all zeros, finite, as state-space tools expect). Its length does not
        change."""
        parts = [np.array([self._k, self._t_prev if self._k else 0.0]), np.array(self._mem),
                 self._pend.ravel(),
                 self._pend_flag.astype(np.float64)]
        if self._states is None:
            parts.append(np.zeros(sum(self._sizes())))
        else:
            parts.extend(self._states)
        return np.concatenate(parts)

    def state_labels(self) -> list[str]:
        """A name for each entry of :meth:`state_vector`: ``k``, ``t_prev``, the loop memory
        (:data:`MEMORY_LABELS`), ``pend_v_0``, ``pend_omega_0``, ... (the delay line),
        ``pend_flag_0``, ..., then ``sensor_0``, ... ``controller_0``, ... per component."""
        d = self.parts.delay
        return (["k", "t_prev", *MEMORY_LABELS]
                + [f"pend_{c}_{i}" for i in range(d + 1) for c in ("v", "omega")]
                + [f"pend_flag_{i}" for i in range(d + 1)]
                + [f"{role}_{i}" for role, m in zip(_STATE_NAMES, self._sizes(), strict=True)
                   for i in range(m)])

    def restore_vector(self, vec, name: str = "vec") -> None:
        """Continue from a :meth:`state_vector` of this tracker.

        Checked first (one line naming ``name``, the caller's name for the vector; the tracker
        is then unchanged): its shape, its
        step count (element 0, an integer in ``[0, 2**53]``), its previous time (element 1,
        finite after the first step) and its delay-line flags (0 or 1). The memory and the
        component states may hold non-finite values (a tracker keeps running past a
        divergence)."""
        d = self.parts.delay
        sizes = self._sizes()
        n = 12 + 3 * (d + 1) + sum(sizes)
        v = arguments.array(vec, name, (n,))
        k = arguments.integer(v[0], name, key="k (element 0)")
        t_prev = -math.inf if k == 0 else arguments.number(v[1], name, key="t_prev (element 1)",
                                                           unit="s")
        j = 12 + 2 * (d + 1)
        flags = v[j:j + d + 1]
        if not np.all((flags == 0.0) | (flags == 1.0)):
            arguments.fail(name, "0 or 1", flags.tolist(),
                           key=f"pend_flag (elements {j} to {j + d})")
        self._k, self._t_prev = k, t_prev
        self._mem = tuple(v[2:12].tolist())
        self._pend = v[12:j].reshape(d + 1, 2).copy()
        self._pend_flag = flags != 0.0
        j += d + 1
        if self._k == 0:
            self._states = self._z_next = None
            return
        out = []
        for m in sizes:
            out.append(v[j:j + m].copy())
            j += m
        self._states = tuple(out)
        self._z_next = np.empty_like(out[2])


_STATE_NAMES = ("sensor", "controller", "observer", "trigger", "actuator")
_STATE_KEYS = ("k", "t_prev", "mem", "pend", "pend_flag")
MEMORY_LABELS = ("V_1", "V_2", "s_1", "s_2", "E_sent_x", "E_sent_y", "E_sent_theta", "d_sent_1",
                 "d_sent_2", "t_last")
"""Names of the loop memory of :func:`etsmc.engine.control_step` (:data:`etsmc.engine.MEMORY`
values, in its order)."""
"""The entries of every :meth:`Tracker.state` (the component states too once ``k > 0``)."""


# -- the two-computer split -------------------------------------------------------------------

PACKET_STRUCT = struct.Struct("<q13d")
"""Wire format of a :class:`Packet`: little-endian ``int64`` step then 13 ``float64`` (112
bytes)."""


class Packet(NamedTuple):
    """What the sensor side sends on an event: the values of (3.42) at the sampling instant."""

    k: int
    """Step index on the sensor side."""
    t: float
    """Sampling time, s."""
    E: tuple[float, float, float]
    """Measured posture error (2.2)."""
    d_hat: tuple[float, float]
    """Disturbance estimate."""
    ref: tuple[float, ...]
    """Reference row (7 values, :data:`etsmc.reference.REF_COLUMNS`)."""

    def to_bytes(self) -> bytes:
        return PACKET_STRUCT.pack(self.k, self.t, *self.E, *self.d_hat, *self.ref)

    @classmethod
    def from_bytes(cls, data: bytes) -> Packet:
        if len(data) != PACKET_STRUCT.size:
            raise ValueError(f"data: a packet is {PACKET_STRUCT.size} bytes, got {len(data)}")
        u = PACKET_STRUCT.unpack(data)
        return cls(u[0], u[1], u[2:5], u[5:7], u[7:14])


def _split_parts(scenario) -> Parts:
    parts = scenario if isinstance(scenario, Parts) else Parts.from_scenario(scenario)
    if parts.delay or parts.lost.any():
        raise ValueError("scenario: channel.loss and channel.delay_steps simulate the link; the "
                         "split runs over a real one (set both to 0)")
    return parts


_NONE = np.zeros(0)
"""The state of a component the other side of the split runs (never read)."""


class SensorSide:
    """The sensor side of the split: sensor, error (2.2), observer, trigger; the loop's own
    :func:`etsmc.engine.sensor_step`.

    Per instant: :meth:`measure` (a :class:`Packet` on an event, else ``None``), then
    :meth:`commit` with the command the actuator side applied (the observer's input term).
    """

    def __init__(self, scenario):
        self.parts = _split_parts(scenario)
        self._drv = drivers(*self.parts.components())
        self._k, self._t_prev = 0, -math.inf
        self._states = None
        self._E_sent, self._d_sent = _ZERO3, _ZERO2

    def measure(self, t: float, pose, ref=None) -> Packet | None:
        """Measure at ``t``; the packet to send, or ``None`` between events."""
        p = self.parts
        t, q, r_k = _inputs(p, self._t_prev, t, pose, ref)
        if self._states is None:
            ws, _, z, w, _ = p.initial_states(q, r_k)
            self._states = (ws, _NONE, z, np.empty_like(z), w, _NONE)
        k = self._k
        several = p.noise.shape[0] > 1
        noise = tuple(p.noise[k].tolist()) if several and k < p.noise.shape[0] else _ZERO3
        _, E, d_hat, _, event = self._drv.sensor_step(k, t, p.dt, q, r_k, noise, self._E_sent,
                                                      self._d_sent, p.kc, p.params,
                                                      self._states)
        self._k, self._t_prev = k + 1, t
        if not event:
            return None
        self._E_sent, self._d_sent = E, d_hat
        return Packet(k, t, E, d_hat, r_k)

    def commit(self, V_observer) -> None:
        """Complete the observer's step with the command its input term sees (the actuator
        side's ``V_observer``) and swap its buffers."""
        p = self.parts
        ws, _, z, z_next, w, _ = self._states
        self._drv.observer_commit(int(p.kc[KC.observer_commit]), p.params[2], z_next,
                                  (float(V_observer[0]), float(V_observer[1])), p.dt)
        self._states = (ws, _NONE, z_next, z, w, _NONE)


class ActuatorSide:
    """The actuator side of the split: controller, zero-order hold, actuator; the loop's own
    :func:`etsmc.engine.controller_step` and :func:`etsmc.engine.actuator_step`.

    Per instant: :meth:`receive` for each packet that arrives, then :meth:`actuate`.
    """

    def __init__(self, scenario):
        self.parts = _split_parts(scenario)
        self._drv = drivers(*self.parts.components())
        self._states = None
        self.V, self.s = _ZERO2, (math.nan, math.nan)
        self._t_last = 0.0

    def receive(self, packet: Packet) -> tuple[float, float]:
        """Compute a new command from ``packet`` (a :class:`Packet` or its bytes) and hold it."""
        if isinstance(packet, bytes | bytearray):
            packet = Packet.from_bytes(bytes(packet))
        p = self.parts
        if self._states is None:
            E, r = np.array(packet.E), np.array(packet.ref)
            ctx = Context(dt=p.dt, n_steps=len(p.lost), surface=p.surface, E0=E, ref0=r,
                          velocity0=p.velocity0, seed=p.seed, scenario=p.scenario)
            x = np.array(p.controller.initial_state(ctx), dtype=np.float64)
            wa = np.array(p.actuator.initial_state(ctx), dtype=np.float64)
            self._states = (_NONE, x, _NONE, _NONE, _NONE, wa)
        V, self.s, _ = self._drv.controller_step(packet.t, self._t_last, tuple(packet.E),
                                                 tuple(packet.ref), tuple(packet.d_hat), p.kc,
                                                 p.params, self._states)
        self._t_last = packet.t
        self.V = V
        return V

    def actuate(self, t: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """``(V_applied, V_observer)`` at ``t``: the held command through the actuator, and the
        command the observer's input term takes (send it back to :meth:`SensorSide.commit`)."""
        p = self.parts
        if self._states is None:
            raise ValueError("t: no packet received yet; the first instant is always an event")
        return self._drv.actuator_step(_time(t), self.V, p.dt, p.kc, p.params, self._states)
