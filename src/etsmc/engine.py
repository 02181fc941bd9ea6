"""The engine: one fixed-step loop for any controller / observer / trigger combination.

Order of operations at each instant ``t_k = k dt`` (``k = 0 .. N``):

1. **measure**: the error ``E_k`` (2.2) from the pose ``q_k`` and the reference row ``ref_k``;
2. **estimate**: the observer's ``d_hat_k`` from its state (robot side, every step);
3. **trigger**: decide whether the sensor side sends ``(E_k, d_hat_k)``; always at ``k = 0``;
4. **compute**: on an event whose packet is not lost, the controller computes a new command
   ``V`` from the sent values; it takes effect ``delay`` steps later (0 by default). Otherwise
   the last command is held (zero-order hold);
5. **log** every quantity of :class:`etsmc.result.Result` at ``t_k``;
6. **check** for divergence (non-finite values or ``|E_x|``, ``|E_y|`` above ``max_error``) and for
   a singular controller (a non-finite command from finite inputs): stop and keep what was
   computed (status ``"diverged"`` or ``"singular"``);
7. **integrate** the plant over ``[t_k, t_k + dt)`` with ``V`` held (Euler or RK4) and **advance**
   the observer by one forward-Euler step (prepared by ``estimate`` in 2, completed with ``V`` by
   ``commit``).

The engine never names a controller: it sees only the kernels of the contracts in
``etsmc.controllers.base``, ``etsmc.observers.base`` and ``etsmc.triggers``, reached by their
codes through :mod:`etsmc.dispatch`. The loop itself, :func:`run_loop`, is written once on plain
arrays; the reference engine runs it in Python and the compiled engine is the very same function
compiled by numba once for every combination (cached on disk, every component kernel inlined,
no reference counting). The disturbance is sampled at every stage time before the loop starts
(:func:`etsmc.signals.sample_stages`), as the reference is.

Channel model (deviation D14): the sensor does not learn that a packet was lost, so the trigger's
"last sent" values are updated on every transmission attempt; a lost packet never reaches the
controller, whose state and command stay as they were.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsmc._kernel import kernel, python_function
from etsmc.dispatch import (
    codes,
    controller_compute,
    controller_surface,
    observer_commit,
    observer_estimate,
    trigger_check,
)
from etsmc.integrators import Tableau, rk_step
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


@kernel(inline=False, refcount=False)
def run_loop(n, dt, q0, ref, dist, ta, tb, kernel_codes, pc, x, po, z, z_next, pt, w,
             max_error, delay, lost, pend, pend_flag, k_scratch, q_log, E_log, V_log, s_log,
             d_log, dh_log, r_log, ev_log, lost_log, log_surface):
    """The loop of the module docstring over ``n`` instants; fills the ``*_log`` arrays
    (``s_log`` only when ``log_surface``: Monte Carlo runs do not need it).

    ``dist[ch, k, i]`` is channel ``ch`` of the disturbance at the stage time ``t_k + c_i dt`` of
    the tableau ``(ta, tb, c)`` (:func:`etsmc.signals.sample_stages`; ``dist[:, k, 0]`` is
    ``d(t_k)``, ``c_0 = 0`` for every explicit method); ``kernel_codes`` holds the five kernel codes
    of :func:`etsmc.dispatch.codes` (controller, observer and trigger kernels).

    The loop allocates nothing: the states ``x`` (controller), ``z`` (observer) and ``w``
    (trigger) hold their initial values and are updated in place, and the work arrays come from
    the caller (:func:`work_arrays`): ``z_next`` like ``z``, ``pend`` ``(n + delay + 1, 2)`` and
    ``pend_flag`` ``(n + delay + 1,)`` for delayed commands (``pend_flag`` all false),
    ``k_scratch`` ``(stages, 3)``. This is what lets it be compiled without numba's reference
    counting (``refcount=False`` of :func:`etsmc._kernel.kernel`), which made it about 1.7x
    faster.

    Returns ``(code, last)``: a ``CODE_*`` status and the number of instants logged.
    """
    cc, cs, oe, oc, tc = (kernel_codes[0], kernel_codes[1], kernel_codes[2], kernel_codes[3],
                          kernel_codes[4])
    q = (q0[0], q0[1], q0[2])
    V = (0.0, 0.0)
    s = (0.0, 0.0)
    E_sent = (0.0, 0.0, 0.0)
    d_sent = (0.0, 0.0)
    t_last = 0.0
    for k in range(n):
        t = k * dt
        # the reference row as a tuple: an array view would cost two atomic reference counts
        r_k = (ref[k, 0], ref[k, 1], ref[k, 2], ref[k, 3], ref[k, 4], ref[k, 5], ref[k, 6])
        E = posture_error(q, r_k)
        d_hat, r = observer_estimate(oe, po, z, t, E, r_k, dt, z_next)
        event = True
        if k > 0:
            event, w = trigger_check(tc, pt, w, t, E, d_hat, E_sent, d_sent, r_k)
        if pend_flag[k]:
            V = (pend[k, 0], pend[k, 1])
        singular = False
        fresh_s = False
        if event:
            E_sent = E
            d_sent = d_hat
            if lost[k]:
                lost_log[k] = True
            else:
                Vc, s, x = controller_compute(cc, pc, x, t, t - t_last, E, r_k, d_hat)
                fresh_s = True
                t_last = t
                singular = not (np.isfinite(Vc[0]) and np.isfinite(Vc[1]))
                if delay == 0:
                    V = Vc
                else:
                    pend[k + delay, 0] = Vc[0]
                    pend[k + delay, 1] = Vc[1]
                    pend_flag[k + delay] = True
        d = (dist[0, k, 0], dist[1, k, 0])
        for i in range(3):
            q_log[k, i] = q[i]
            E_log[k, i] = E[i]
        if log_surface:
            if not fresh_s:  # between events: the sliding variable at the current measurement
                s = controller_surface(cs, pc, x, E, r_k)
            s_log[k, 0] = s[0]
            s_log[k, 1] = s[1]
        for i in range(2):
            V_log[k, i] = V[i]
            d_log[k, i] = d[i]
            dh_log[k, i] = d_hat[i]
            r_log[k, i] = r[i]
        ev_log[k] = event
        finite_in = (np.isfinite(E[0]) and np.isfinite(E[1]) and np.isfinite(E[2])
                     and np.isfinite(d_hat[0]) and np.isfinite(d_hat[1]))
        if singular and finite_in:
            return CODE_SINGULAR, k + 1
        if not (finite_in and np.isfinite(q[0]) and np.isfinite(q[1]) and np.isfinite(q[2])
                and np.isfinite(V[0]) and np.isfinite(V[1])):
            return CODE_NONFINITE, k + 1
        if max(abs(E[0]), abs(E[1])) > max_error:
            return CODE_BOUND, k + 1
        if k == n - 1:
            break
        q = rk_step(q, V, dt, ta, tb, dist, k, k_scratch)
        observer_commit(oc, po, z_next, V, dt)
        z, z_next = z_next, z  # two buffers, swapped: no state is allocated per step
    return CODE_OK, n


@kernel
def work_arrays(n: int, delay: int, z0: np.ndarray, stages: int) -> tuple:
    """``(z_next, pend, pend_flag, k_scratch)`` for :func:`run_loop` over ``n`` instants (the
    engine's runs and the Monte Carlo batch allocate them here, once per run or per batch)."""
    return (np.empty_like(z0), np.zeros((n + delay + 1, 2)),
            np.zeros(n + delay + 1, dtype=np.bool_), np.empty((stages, 3)))


def disturbance_table(loop: Loop) -> np.ndarray:
    """The disturbance at every stage time of the loop's grid, shape
    ``(2, n_steps + 1, stages)``."""
    d, tab = loop.disturbance, loop.tableau
    return sample_stages(loop.dt, tab.c, d.offset, d.amp, d.freq, d.phase,
                         np.empty((2, loop.n_steps + 1, len(tab.c))))


def run(loop: Loop, config: dict | None = None, engine: str = "compiled") -> Result:
    """Run the loop with the ``"compiled"`` engine (default: :func:`run_loop` compiled once by
    numba for every combination, cached on disk; the reference engine when numba is absent or
    disabled) or the ``"reference"`` engine (the same loop run by Python, calling the kernels
    through :mod:`etsmc.dispatch`; with ``ETSMC_JIT=0`` nothing at all is compiled)."""
    if engine not in ("compiled", "reference"):
        raise ValueError(f"engine must be 'compiled' or 'reference', got {engine!r}")
    n = loop.n_steps + 1
    logs = {name: np.full((n, m), np.nan) for name, m in
            (("q", 3), ("E", 3), ("V", 2), ("s", 2), ("d", 2), ("d_hat", 2), ("r", 2))}
    event_log = np.zeros(n, dtype=np.bool_)
    lost_log = np.zeros(n, dtype=np.bool_)
    lost = loop.lost if loop.lost is not None else np.zeros(n, dtype=np.bool_)
    ctrl = loop.controller
    kinds = np.array(codes(ctrl, loop.observer, loop.trigger), dtype=np.int64)
    fn = run_loop if engine == "compiled" else python_function(run_loop)
    z = loop.observer_z0.copy()
    work = work_arrays(n, int(loop.delay), z, len(loop.tableau.b))
    code, last = fn(n, loop.dt, loop.q0.astype(np.float64), loop.ref, disturbance_table(loop),
                    loop.tableau.a, loop.tableau.b, kinds, loop.controller_p,
                    loop.controller_x0.copy(), loop.observer_p, z, work[0], loop.trigger_p,
                    loop.trigger_w0.copy(), float(loop.max_error), int(loop.delay), lost,
                    work[1], work[2], work[3], logs["q"], logs["E"], logs["V"], logs["s"],
                    logs["d"], logs["d_hat"], logs["r"], event_log, lost_log, True)
    t_fail = (last - 1) * loop.dt
    status, message = {
        CODE_OK: (STATUS_OK, ""),
        CODE_NONFINITE: (STATUS_DIVERGED, f"non-finite value at t = {t_fail:.6g} s"),
        CODE_BOUND: (STATUS_DIVERGED, f"|E_x| or |E_y| exceeded max_error = "
                                      f"{loop.max_error:g} m at t = {t_fail:.6g} s"),
        CODE_SINGULAR: (STATUS_SINGULAR, f"controller {ctrl.name!r} returned a non-finite "
                                         f"command at t = {t_fail:.6g} s from finite inputs "
                                         f"(input matrix singular)"),
    }[int(code)]
    t_grid = np.arange(n) * loop.dt
    return Result(t=t_grid[:last], q=logs["q"][:last], q_ref=loop.ref[:last, :3].copy(),
                  E=logs["E"][:last], V=logs["V"][:last], s=logs["s"][:last],
                  d=logs["d"][:last], d_hat=logs["d_hat"][:last], r=logs["r"][:last],
                  event=event_log[:last], lost=lost_log[:last], dt=loop.dt, status=status,
                  message=message, config=config or {})
