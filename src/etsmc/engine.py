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
``etsmc.controllers.base``, ``etsmc.observers.base`` and ``etsmc.triggers``. The loop itself,
:func:`run_loop`, is written once on plain arrays; the reference engine runs it in Python and
the compiled engine (:mod:`etsmc.compiled`) compiles the very same function.

Channel model (deviation D14): the sensor does not learn that a packet was lost, so the trigger's
"last sent" values are updated on every transmission attempt; a lost packet never reaches the
controller, whose state and command stay as they were.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsmc._kernel import kernel, python_function
from etsmc.integrators import Tableau, rk_step_d0
from etsmc.plant import posture_error
from etsmc.result import STATUS_DIVERGED, STATUS_OK, STATUS_SINGULAR, Result
from etsmc.signals import Signal, disturbance_value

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


@kernel(inline=False)
def run_loop(n, dt, q0, ref, d_off, d_amp, d_freq, d_phase, ta, tb, tc,
             c_compute, c_surface, pc, x0, o_estimate, o_commit, po, z0, t_check, pt, w0,
             max_error, delay, lost, q_log, E_log, V_log, s_log, d_log, dh_log, r_log, ev_log,
             lost_log, log_surface):
    """The loop of the module docstring over ``n`` instants; fills the ``*_log`` arrays
    (``s_log`` only when ``log_surface``: Monte Carlo runs do not need it).

    Returns ``(code, last)``: a ``CODE_*`` status and the number of instants logged.
    """
    q = (q0[0], q0[1], q0[2])
    x, w = x0, w0
    z = z0.copy()
    z_next = np.empty_like(z0)
    V = (0.0, 0.0)
    s = (0.0, 0.0)
    pend = np.zeros((n + delay + 1, 2))
    pend_flag = np.zeros(n + delay + 1, dtype=np.bool_)
    E_sent = (0.0, 0.0, 0.0)
    d_sent = (0.0, 0.0)
    t_last = 0.0
    k_scratch = np.empty((tb.shape[0], 3))
    for k in range(n):
        t = k * dt
        r_k = ref[k]
        E = posture_error(q, r_k)
        d_hat, r = o_estimate(po, z, t, E, r_k, dt, z_next)
        event = True
        if k > 0:
            event, w = t_check(pt, w, t, E, d_hat, E_sent, d_sent, r_k)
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
                Vc, s, x = c_compute(pc, x, t, t - t_last, E, r_k, d_hat)
                fresh_s = True
                t_last = t
                singular = not (np.isfinite(Vc[0]) and np.isfinite(Vc[1]))
                if delay == 0:
                    V = Vc
                else:
                    pend[k + delay, 0] = Vc[0]
                    pend[k + delay, 1] = Vc[1]
                    pend_flag[k + delay] = True
        d = disturbance_value(t, d_off, d_amp, d_freq, d_phase)
        for i in range(3):
            q_log[k, i] = q[i]
            E_log[k, i] = E[i]
        if log_surface:
            if not fresh_s:  # between events: the sliding variable at the current measurement
                s = c_surface(pc, x, E, r_k)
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
        q = rk_step_d0(q, V, t, dt, ta, tb, tc, d_off, d_amp, d_freq, d_phase, d, k_scratch)
        o_commit(po, z_next, V, dt)
        z, z_next = z_next, z  # two buffers, swapped: no state is allocated per step
    return CODE_OK, n


def run(loop: Loop, config: dict | None = None, engine: str = "compiled") -> Result:
    """Run the loop with the ``"compiled"`` engine (default: one cached compilation for every
    combination, :mod:`etsmc.compiled`), the ``"specialized"`` engine (compiled per combination
    and process, faster per step, slower to start) or the ``"reference"`` engine (the same loop
    as a Python function, calling the Python functions of the component kernels; with
    ``ETSMC_JIT=0`` nothing at all is compiled)."""
    n = loop.n_steps + 1
    logs = {name: np.full((n, m), np.nan) for name, m in
            (("q", 3), ("E", 3), ("V", 2), ("s", 2), ("d", 2), ("d_hat", 2), ("r", 2))}
    event_log = np.zeros(n, dtype=np.bool_)
    lost_log = np.zeros(n, dtype=np.bool_)
    lost = loop.lost if loop.lost is not None else np.zeros(n, dtype=np.bool_)
    ctrl, obs, trig = loop.controller, loop.observer, loop.trigger
    kernels = (ctrl.compute, ctrl.surface, obs.estimate, obs.commit, trig.check)
    fn = python_function(run_loop)
    if engine == "reference":
        kernels = tuple(python_function(k) for k in kernels)
    elif engine in ("compiled", "specialized"):
        from etsmc import compiled

        if compiled.available() and engine == "compiled":
            fn = compiled.loop()
            kernels = compiled.typed_kernels(*kernels)
        elif compiled.available():
            fn = compiled.specialized()[0]
    else:
        raise ValueError(f"engine must be 'compiled', 'specialized' or 'reference', got {engine!r}")
    c_compute, c_surface, o_estimate, o_commit, t_check = kernels
    dist, tab = loop.disturbance, loop.tableau
    code, last = fn(n, loop.dt, loop.q0.astype(np.float64), loop.ref, dist.offset, dist.amp,
                    dist.freq, dist.phase, tab.a, tab.b, tab.c, c_compute, c_surface,
                    loop.controller_p, loop.controller_x0, o_estimate, o_commit, loop.observer_p,
                    loop.observer_z0, t_check, loop.trigger_p, loop.trigger_w0,
                    float(loop.max_error), int(loop.delay), lost, logs["q"], logs["E"],
                    logs["V"], logs["s"], logs["d"], logs["d_hat"], logs["r"], event_log,
                    lost_log, True)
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
