"""The engine: one fixed-step loop for any sensor / trigger / observer / controller / actuator /
plant combination.

The loop has explicit stages (``docs/stages.md``):

```
reference -> sensor -> trigger -(packet)-> observer + controller -> hold -> actuator -> plant
```

Order of operations at each instant ``t_k = k dt`` (``k = 0 .. N``), written once in
:func:`control_step`:

1. **measure**: the sensor's pose ``q_m`` from the true pose ``q_k`` (noise, quantisation, rate);
   the error ``E_k`` (2.2) of ``q_m`` from the reference row ``ref_k`` (and, for the log and the
   metrics, the true error);
2. **estimate**: the observer's ``d_hat_k`` from its state (robot side, every step);
3. **trigger**: decide whether the sensor side sends ``(E_k, d_hat_k)``; always at ``k = 0``;
4. **compute**: on an event whose packet is not lost, the controller computes a new command
   ``V`` from the sent values; it takes effect ``delay`` steps later (0 by default). Otherwise
   the last command is held (zero-order hold);
5. **actuate**: the actuator turns the held command into the applied one (limits, faults);
6. **log** every quantity of :class:`etsmc.result.Result` at ``t_k``;
7. **check** for divergence (non-finite values or ``|E_x|``, ``|E_y|`` of the true error above
   ``max_error``) and for a singular controller (a non-finite command from finite inputs): stop
   and keep what was computed (status ``"diverged"`` or ``"singular"``);

then the driver **integrates** the plant over ``[t_k, t_k + dt)`` with the applied command held
and **advances** the observer by one forward-Euler step (prepared by ``estimate`` in 2,
completed by ``commit`` with the applied or the commanded command, as the actuator's
``observer_sees`` says).

Three drivers share :func:`control_step` and differ only in who owns time and the plant:
:func:`run_loop` (compiled, the plant a compiled kernel), :func:`run_stepped` (a plant stepped
from Python, such as MuJoCo's) and :class:`etsmc.online.Tracker` (a robot's measurements).

The engine never names a component: it sees only the kernels of the contracts in
``etsmc.controllers.base``, ``etsmc.observers.base``, ``etsmc.triggers``, ``etsmc.sensors``,
``etsmc.actuators`` and ``etsmc.plants``, reached by their codes through :mod:`etsmc.dispatch`.
The reference engine runs the same loop in Python; the compiled engine is the very same function
compiled by numba once for every combination (cached on disk, every component kernel inlined,
no reference counting). The disturbance is sampled at every stage time before the loop starts
(:func:`etsmc.signals.sample_stages`), as the reference and the sensor noise are.

Channel model (deviation D14): the sensor does not learn that a packet was lost, so the trigger's
"last sent" values are updated on every transmission attempt; a lost packet never reaches the
controller, whose state and command stay as they were.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from dataclasses import dataclass, field

import numpy as np

from etsmc._kernel import kernel, template
from etsmc.components.contract import ACTUATOR, ACTUATOR_MEMORY, layout
from etsmc.dispatch import (
    KC,
    actuator_apply,
    codes,
    controller_compute,
    controller_surface,
    observer_commit,
    observer_estimate,
    plant_step,
    sensor_measure,
    trigger_check,
)
from etsmc.integrators import Tableau
from etsmc.plant import posture_error
from etsmc.result import STATUS_DIVERGED, STATUS_OK, STATUS_SINGULAR, Result
from etsmc.signals import Signal, sample_stages

CODE_OK, CODE_NONFINITE, CODE_BOUND, CODE_SINGULAR = 0, 1, 2, 3


@dataclass(frozen=True)
class Loop:
    """Everything the loop needs, already packed: component kernels, parameter arrays, states."""

    dt: float
    n_steps: int
    q0: np.ndarray
    ref: np.ndarray  # (n_steps + 1, 7)
    disturbance: Signal
    tableau: Tableau
    controller: object
    controller_p: np.ndarray
    controller_x0: np.ndarray
    observer: object
    observer_p: np.ndarray
    observer_z0: np.ndarray
    trigger: object
    trigger_p: np.ndarray
    trigger_w0: np.ndarray
    max_error: float
    delay: int = 0
    lost: np.ndarray | None = None  # (n_steps + 1,) bool: packet of step k lost if sent
    sensor: object = None
    sensor_p: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sensor_w0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    noise: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    """Standard-normal draws of the sensor, ``(n_steps + 1, 3)``, or one row of zeros."""
    actuator: object = None
    actuator_p: np.ndarray = field(default_factory=lambda: np.ones(1))
    actuator_w0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plant: object = None
    plant_p: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plant_x0: np.ndarray | None = None
    """Initial plant state (the pose first); ``None``: the pose ``q0``."""
    seed: int = 0
    """The run's seed (:mod:`etsmc.randomness`): ``noise`` and ``lost`` were drawn with it."""

    def components(self) -> tuple:
        """The loop's component records: controller, observer, trigger, sensor, actuator,
        plant."""
        return (self.controller, self.observer, self.trigger, self.sensor, self.actuator,
                self.plant)

    def kernel_codes(self) -> np.ndarray:
        """The codes of its components' kernels (:func:`etsmc.dispatch.codes`)."""
        return np.array(codes(*self.components()), dtype=np.int64)

    def plant_state(self) -> np.ndarray:
        return np.array(self.q0 if self.plant_x0 is None else self.plant_x0, dtype=np.float64)


MEM = layout("Memory", "v", "omega", "s_1", "s_2", "E_x_sent", "E_y_sent", "E_theta_sent",
             "d_1_sent", "d_2_sent", "t_last")
"""The loop's memory tuple of :func:`control_step`: the held command, the last sliding variable,
the values last sent, the time of the last command."""
MEMORY = len(MEM)
P = layout("Params", "sensor", "controller", "observer", "trigger", "actuator")
"""The loop's grouped parameter arrays."""
S = layout("States", "sensor", "controller", "observer", "observer_next", "trigger", "actuator")
"""The loop's grouped component states (the observer's two buffers: its state and its prepared
next step)."""
LOGS = (("q", 3), ("E", 3), ("E_meas", 3), ("V", 2), ("V_applied", 2), ("s", 2), ("d", 2),
        ("d_hat", 2), ("r", 2))
"""The logged arrays of a run and their widths (the arrays of :class:`etsmc.result.Result`)."""
G = layout("Logs", *(name for name, _ in LOGS))
"""The loop's grouped logs (:data:`LOGS`)."""
F = layout("Flags", "event", "lost")
"""The loop's grouped flags."""


@kernel
def observer_input(pa, wa, V, Va):
    """The command the observer's input term takes, as the actuator's ``observer_sees`` code at
    the head of its parameters says (:data:`etsmc.components.contract.ACTUATOR`): the applied
    one ``Va`` (1), the commanded one ``V`` (0) or the limited one before faults (2), which the
    actuator keeps at the head of its memory (:data:`~etsmc.components.contract.ACTUATOR_MEMORY`)."""
    if pa[ACTUATOR.observer_sees] == 1.0:
        return Va
    if pa[ACTUATOR.observer_sees] == 2.0:
        return (wa[ACTUATOR_MEMORY.v_limited], wa[ACTUATOR_MEMORY.omega_limited])
    return V


@template
def sensor_step(k, t, dt, q, r_k, noise_k, E_sent, d_sent, kc, params, states):
    """Steps 1-3, on the sensor side, at instant ``k``: the sensor's pose from the true pose
    ``q`` (a passthrough sensor's code is -1: the true pose), the error (2.2), the observer's
    estimate (its step prepared in ``z_next``) and the trigger against the last values sent
    (always an event at ``k = 0``). Returns ``(E_true, E, d_hat, r, event)``."""
    ps, po, pt = params[P.sensor], params[P.observer], params[P.trigger]
    ws, z, z_next, w = states[S.sensor], states[S.observer], states[S.observer_next], \
        states[S.trigger]
    E_true = posture_error(q, r_k)
    E = E_true
    if kc[KC.sensor_measure] >= 0:
        E = posture_error(sensor_measure(kc[KC.sensor_measure], ps, ws, k, q, noise_k), r_k)
    d_hat, r = observer_estimate(kc[KC.observer_estimate], po, z, t, E, r_k, dt, z_next)
    event = True
    if k > 0:
        event, w = trigger_check(kc[KC.trigger_check], pt, w, t, E, d_hat, E_sent, d_sent, r_k)
    return E_true, E, d_hat, r, event


@template
def controller_step(t, t_last, E, r_k, d_hat, kc, params, states):
    """Step 4, on the actuator side, for a sample received at ``t`` (sent at that instant): the
    controller's command from the sent values, over the interval ``t - t_last`` since its last
    command. Returns ``(V, s, singular)``: a non-finite command from finite inputs is singular."""
    Vc, s, _ = controller_compute(kc[KC.controller_compute], params[P.controller],
                                  states[S.controller], t, t - t_last, E, r_k, d_hat)
    return Vc, s, not (np.isfinite(Vc[0]) and np.isfinite(Vc[1]))


@template
def actuator_step(t, V, dt, kc, params, states):
    """Step 5: the actuator turns the held command ``V`` into the applied one (a passthrough
    actuator's code is -1: ``V`` itself). Returns ``(V_applied, V_observer)``: the command for
    the plant and the one the observer's ``commit`` takes (:func:`observer_input`)."""
    pa, wa = params[P.actuator], states[S.actuator]
    Va = V
    if kc[KC.actuator_apply] >= 0:
        Va = actuator_apply(kc[KC.actuator_apply], pa, wa, t, V, dt)
    return Va, observer_input(pa, wa, V, Va)


@template
def control_step(k, t, dt, q, r_k, d_k, noise_k, lost_k, mem, kc, params, states, delay,
                 max_error, pend, pend_flag, row, logs, flags, log_surface):
    """Steps 1-7 of the module docstring at instant ``k`` (time ``t``, true pose ``q``, reference
    row ``r_k``, disturbance ``d_k``, sensor draws ``noise_k``, whether a packet sent now is lost),
    logged at row ``row`` of the logs: :func:`sensor_step`, the channel (loss, delay line),
    :func:`controller_step` on a received sample, :func:`actuator_step`, the log and the status.

    ``mem`` is the loop's memory (:data:`MEMORY`, offsets :data:`MEM`), passed in and returned.
    ``params`` is the parameter arrays (offsets :data:`P`); ``states`` the component states
    (offsets :data:`S`), updated in place (the observer's prepared step goes to its second
    buffer); delayed commands wait in the ring buffers ``pend`` ``(delay + 1, 2)`` /
    ``pend_flag`` ``(delay + 1,)``. ``logs`` and ``flags`` are the log arrays of :data:`LOGS` and
    ``(event, lost)``. Grouped in tuples because numba inlines no call of more than about 30
    arguments.

    Returns ``(mem, V_applied, V_observer, code)``: the command for the plant, the one the
    observer's ``commit`` takes, and a ``CODE_*`` status.
    """
    V = (mem[MEM.v], mem[MEM.omega])
    s = (mem[MEM.s_1], mem[MEM.s_2])
    E_sent = (mem[MEM.E_x_sent], mem[MEM.E_y_sent], mem[MEM.E_theta_sent])
    d_sent = (mem[MEM.d_1_sent], mem[MEM.d_2_sent])
    t_last = mem[MEM.t_last]
    E_true, E, d_hat, r, event = sensor_step(k, t, dt, q, r_k, noise_k, E_sent, d_sent, kc,
                                             params, states)
    if delay > 0:
        slot = k % (delay + 1)
        if pend_flag[slot]:
            V = (pend[slot, 0], pend[slot, 1])
            pend_flag[slot] = False
    singular = False
    fresh_s = False
    if event:
        E_sent = E
        d_sent = d_hat
        if lost_k:
            flags[F.lost][row] = True
        else:
            Vc, s, singular = controller_step(t, t_last, E, r_k, d_hat, kc, params, states)
            fresh_s = True
            t_last = t
            if delay == 0:
                V = Vc
            else:
                slot = (k + delay) % (delay + 1)
                pend[slot, 0] = Vc[0]
                pend[slot, 1] = Vc[1]
                pend_flag[slot] = True
    Va, Vo = actuator_step(t, V, dt, kc, params, states)
    q_log, E_log, Em_log = logs[G.q], logs[G.E], logs[G.E_meas]
    for i in range(3):
        q_log[row, i] = q[i]
        E_log[row, i] = E_true[i]
        Em_log[row, i] = E[i]
    if log_surface:
        if not fresh_s:  # between events: the sliding variable at the current measurement
            s = controller_surface(kc[KC.controller_surface], params[P.controller],
                                   states[S.controller], E, r_k)
        logs[G.s][row, 0] = s[0]
        logs[G.s][row, 1] = s[1]
    V_log, Va_log, d_log, dh_log, r_log = (logs[G.V], logs[G.V_applied], logs[G.d],
                                           logs[G.d_hat], logs[G.r])
    for i in range(2):
        V_log[row, i] = V[i]
        Va_log[row, i] = Va[i]
        d_log[row, i] = d_k[i]
        dh_log[row, i] = d_hat[i]
        r_log[row, i] = r[i]
    flags[F.event][row] = event
    mem = (V[0], V[1], s[0], s[1], E_sent[0], E_sent[1], E_sent[2], d_sent[0], d_sent[1],
           t_last)
    finite_in = (np.isfinite(E[0]) and np.isfinite(E[1]) and np.isfinite(E[2])
                 and np.isfinite(d_hat[0]) and np.isfinite(d_hat[1]))
    if singular and finite_in:
        return mem, Va, Vo, CODE_SINGULAR
    if not (finite_in and np.isfinite(q[0]) and np.isfinite(q[1]) and np.isfinite(q[2])
            and np.isfinite(Va[0]) and np.isfinite(Va[1])):
        return mem, Va, Vo, CODE_NONFINITE
    if max(abs(E_true[0]), abs(E_true[1])) > max_error:
        return mem, Va, Vo, CODE_BOUND
    return mem, Va, Vo, CODE_OK


@template(inline=False, refcount=False)
def run_loop(n, dt, ref, dist, noise, lost, ta, tb, kc, xp, pp, params, ws, x, z, z_next, w,
             wa, max_error, delay, pend, pend_flag, k_scratch, logs, flags, log_surface):
    """The loop: :func:`control_step` at each of ``n`` instants, then the plant kernel on its
    state ``xp`` (the pose first) and the observer's ``commit``; fills the logs (``s`` only when
    ``log_surface``: Monte Carlo runs do not need it).

    ``dist[ch, k, i]`` is channel ``ch`` of the disturbance at the stage time ``t_k + c_i dt`` of
    the tableau ``(ta, tb, c)`` (:func:`etsmc.signals.sample_stages`; ``dist[:, k, 0]`` is
    ``d(t_k)``, ``c_0 = 0`` for every explicit method); ``noise`` holds the sensor's draws (one row
    of zeros for a sensor that draws none); ``kc`` the kernel codes of
    :func:`etsmc.dispatch.codes`; ``params``, ``logs`` and ``flags`` as in :func:`control_step`,
    the states one by one.

    The loop allocates nothing: every state is updated in place and the work arrays come from the
    caller (:func:`work_arrays`): ``z_next`` like ``z``, ``pend`` ``(delay + 1, 2)`` and
    ``pend_flag`` ``(delay + 1,)`` (all false), ``k_scratch`` ``(stages, 5)``. This is what lets
    it be compiled without numba's reference counting (``refcount=False`` of
    :func:`etsmc._kernel.kernel`), which made it about 1.7x faster.

    Returns ``(code, last)``: a ``CODE_*`` status and the number of instants logged.
    """
    mem = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    several = noise.shape[0] > 1
    for k in range(n):
        # the reference row as a tuple: an array view would cost two atomic reference counts
        r_k = (ref[k, 0], ref[k, 1], ref[k, 2], ref[k, 3], ref[k, 4], ref[k, 5], ref[k, 6])
        j = k if several else 0
        mem, Va, Vo, code = control_step(
            k, k * dt, dt, (xp[0], xp[1], xp[2]), r_k, (dist[0, k, 0], dist[1, k, 0]),
            (noise[j, 0], noise[j, 1], noise[j, 2]), lost[k], mem, kc, params,
            (ws, x, z, z_next, w, wa), delay, max_error, pend, pend_flag, k, logs, flags,
            log_surface)
        if code != CODE_OK:
            return code, k + 1
        if k == n - 1:
            break
        plant_step(kc[KC.plant_step], pp, xp, Va, dt, ta, tb, dist, k, k_scratch)
        observer_commit(kc[KC.observer_commit], params[P.observer], z_next, Vo, dt)
        z, z_next = z_next, z  # two buffers, swapped: no state is allocated per step
    return CODE_OK, n


@kernel
def work_arrays(delay: int, z0: np.ndarray, stages: int) -> tuple:
    """``(z_next, pend, pend_flag, k_scratch)`` for :func:`run_loop` (the engine's runs and the
    Monte Carlo batch allocate them here, once per run or per batch): the observer's second
    buffer, the delay line as a ring buffer of ``delay + 1`` commands, the stage scratch."""
    return (np.empty_like(z0), np.zeros((delay + 1, 2)), np.zeros(delay + 1, dtype=np.bool_),
            np.empty((stages, 5)))


def disturbance_table(loop: Loop) -> np.ndarray:
    """The disturbance at every stage time of the loop's grid, shape
    ``(2, n_steps + 1, stages)``."""
    d, tab = loop.disturbance, loop.tableau
    return sample_stages(loop.dt, tab.c, d.offset, d.amp, d.freq, d.phase,
                         np.empty((2, loop.n_steps + 1, len(tab.c))))




def _prepare(loop: Loop):
    """Logs, masks, codes and fresh component states of one run."""
    n = loop.n_steps + 1
    logs = {name: np.full((n, m), np.nan) for name, m in LOGS}
    flags = {"event": np.zeros(n, dtype=np.bool_), "lost": np.zeros(n, dtype=np.bool_)}
    lost = loop.lost if loop.lost is not None else np.zeros(n, dtype=np.bool_)
    z = loop.observer_z0.copy()
    work = work_arrays(int(loop.delay), z, len(loop.tableau.b))
    states = {"x": loop.controller_x0.copy(), "z": z, "w": loop.trigger_w0.copy(),
              "ws": loop.sensor_w0.copy(), "wa": loop.actuator_w0.copy()}
    return n, logs, flags, lost, work, states


def _params(loop: Loop) -> tuple:
    """``(sensor, controller, observer, trigger, actuator)`` parameter arrays."""
    return (loop.sensor_p, loop.controller_p, loop.observer_p, loop.trigger_p, loop.actuator_p)


def _result(loop: Loop, code: int, last: int, logs: dict, flags: dict, config) -> Result:
    t_fail = (last - 1) * loop.dt
    status, message = {
        CODE_OK: (STATUS_OK, ""),
        CODE_NONFINITE: (STATUS_DIVERGED, f"non-finite value at t = {t_fail:.6g} s"),
        CODE_BOUND: (STATUS_DIVERGED, f"|E_x| or |E_y| exceeded max_error = "
                                      f"{loop.max_error:g} m at t = {t_fail:.6g} s"),
        CODE_SINGULAR: (STATUS_SINGULAR, f"controller {loop.controller.name!r} returned a "
                                         f"non-finite command at t = {t_fail:.6g} s from finite "
                                         "inputs" + (" (input matrix singular)" if getattr(
                                             loop.controller, "input_matrix", False) else "")),
    }[int(code)]
    t_grid = np.arange(loop.n_steps + 1) * loop.dt
    cut = {name: arr[:last] for name, arr in logs.items()}
    return Result(t=t_grid[:last], q_ref=loop.ref[:last, :3].copy(), **cut,
                  event=flags["event"][:last], lost=flags["lost"][:last], dt=loop.dt,
                  status=status, message=message, config=config or {})


class PythonDriverWarning(UserWarning):
    """A loop runs in the Python driver because a component is written in plain Python (slow,
    the same numbers as compiled components would give)."""


@dataclass(frozen=True)
class Drivers:
    """The loop's functions for one way of running it (:func:`drivers`)."""

    compiled: bool
    run_loop: object
    control_step: object
    sensor_step: object
    controller_step: object
    actuator_step: object
    observer_commit: object
    batch_metrics: object
    plant_step: object
    sensor_measure: object


def drivers(*components, engine: str = "compiled") -> Drivers:
    """The loop for ``components``: compiled (generated for the registry, cached on disk:
    :mod:`etsmc.components.generate`) when ``engine = "compiled"``, numba is there and every
    component is compiled; otherwise the Python driver, this module's templates run by Python
    through :mod:`etsmc.dispatch` (with a :class:`PythonDriverWarning`, once per component
    kind, when a plain-Python component is the reason)."""
    from etsmc import dispatch
    from etsmc._kernel import JIT

    if engine not in ("compiled", "reference"):
        raise ValueError(f"engine must be 'compiled' or 'reference', got {engine!r}")
    fast = engine == "compiled" and JIT and dispatch.compiled(*components)
    if fast:
        from etsmc.components.generate import compiled

        ns = vars(compiled())
    else:
        from etsmc import montecarlo

        for c in components:
            if engine == "compiled" and JIT and not getattr(c, "compiled", True):
                _python_warning(c)
        ns = {**globals(), "batch_metrics": montecarlo.batch_metrics, "plant_step": plant_step,
              "sensor_measure": sensor_measure}
    return Drivers(fast, *(ns[f.name] for f in dataclasses.fields(Drivers)[1:]))


@functools.cache
def _python_warning(component) -> None:
    warnings.warn(f"{component.role} {component.kind!r} is written in plain Python: the loop runs "
                  "in Python (slow; the same numbers as compiled kernels would give)",
                  PythonDriverWarning, stacklevel=4)


def run(loop: Loop, config: dict | None = None, engine: str = "compiled") -> Result:
    """Run the loop with the ``"compiled"`` engine (default: :func:`run_loop` compiled by numba
    for the registry of components, cached on disk; the Python driver when numba is absent or
    disabled, or a component is written in plain Python) or the ``"reference"`` engine (the same
    loop run by Python, calling the kernels' Python functions through :mod:`etsmc.dispatch`;
    with ``ETSMC_JIT=0`` nothing at all is compiled)."""
    drv = drivers(*loop.components(), engine=engine)
    n, logs, flags, lost, work, st = _prepare(loop)
    kinds = loop.kernel_codes()
    if kinds[KC.plant_step] < 0:
        raise ValueError(f"plant {getattr(loop.plant, 'name', loop.plant)!r} is stepped from "
                         "Python: use etsmc.engine.run_stepped")
    code, last = drv.run_loop(
        n, loop.dt, loop.ref, disturbance_table(loop), loop.noise, lost, loop.tableau.a,
        loop.tableau.b, kinds, loop.plant_state(), loop.plant_p, _params(loop), st["ws"],
        st["x"], st["z"], work[0], st["w"], st["wa"], float(loop.max_error), int(loop.delay),
        work[1], work[2], work[3], tuple(logs[name] for name, _ in LOGS),
        (flags["event"], flags["lost"]), True)
    return _result(loop, code, last, logs, flags, config)


def run_stepped(loop: Loop, plant, config: dict | None = None, velocity=None,
                engine: str = "compiled") -> Result:
    """The driver for a plant stepped from Python (MuJoCo's): the same :func:`control_step`
    (compiled, as :func:`drivers` says) at each instant, then ``plant.step(V_applied, d, dt)`` and
    the observer's ``commit``. ``plant`` has ``reset(q0, velocity)``, ``pose()`` and
    ``step(V, d, dt)``; the disturbance is held over each control period; ``velocity`` is the
    robot's body velocity at ``t = 0`` (at rest when ``None``)."""
    drv = drivers(*(c for c in loop.components() if c is not loop.plant), engine=engine)
    n, logs, flags, lost, work, st = _prepare(loop)
    kc = loop.kernel_codes()
    dist = disturbance_table(loop)
    noise = loop.noise
    z, z_next = st["z"], work[0]
    mem = (0.0,) * MEMORY
    params = _params(loop)
    log_t = tuple(logs[name] for name, _ in LOGS)
    flag_t = (flags["event"], flags["lost"])
    if velocity is None or not any(velocity):
        plant.reset(np.asarray(loop.q0, dtype=float))
    else:
        plant.reset(np.asarray(loop.q0, dtype=float), velocity=tuple(velocity))
    code, last = CODE_OK, n
    for k in range(n):
        r_k = tuple(float(v) for v in loop.ref[k])
        d_k = (float(dist[0, k, 0]), float(dist[1, k, 0]))
        j = k if noise.shape[0] > 1 else 0
        q = tuple(float(v) for v in plant.pose())
        mem, Va, Vo, code = drv.control_step(
            k, k * loop.dt, loop.dt, q, r_k, d_k, tuple(float(v) for v in noise[j]),
            bool(lost[k]), mem, kc, params, (st["ws"], st["x"], z, z_next, st["w"], st["wa"]),
            int(loop.delay), float(loop.max_error), work[1], work[2], k, log_t, flag_t, True)
        if code != CODE_OK:
            last = k + 1
            break
        if k == n - 1:
            break
        plant.step(Va, d_k, loop.dt)
        drv.observer_commit(kc[KC.observer_commit], loop.observer_p, z_next, Vo, loop.dt)
        z, z_next = z_next, z
    return _result(loop, code, last, logs, flags, config)
