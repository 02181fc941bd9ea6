"""The engine: one fixed-step loop for any controller / observer / trigger combination.

Order of operations at each instant ``t_k = k dt`` (``k = 0 .. N``):

1. **measure**: the error ``E_k`` (2.2) from the pose ``q_k`` and the reference row ``ref_k``;
2. **estimate**: the observer's ``d_hat_k`` from its state (robot side, every step);
3. **trigger**: decide whether the sensor side sends ``(E_k, d_hat_k)``; always at ``k = 0``;
4. **compute**: on an event the controller computes a new command ``V`` from the sent values;
   otherwise the last command is held (zero-order hold);
5. **log** every quantity of :class:`etsmc.result.Result` at ``t_k``;
6. **check** for divergence (non-finite values or ``|E_x|``, ``|E_y|`` above ``max_error``) and for
   a singular controller (a non-finite command from finite inputs): stop and keep what was
   computed (status ``"diverged"`` or ``"singular"``);
7. **integrate** the plant over ``[t_k, t_k + dt)`` with ``V`` held (Euler or RK4) and **advance**
   the observer by one forward-Euler step.

The engine never names a controller: it sees only the kernels of the contracts in
``etsmc.controllers.base``, ``etsmc.observers.base`` and ``etsmc.triggers``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsmc.integrators import Tableau, rk_step
from etsmc.plant import posture_error
from etsmc.result import STATUS_DIVERGED, STATUS_OK, STATUS_SINGULAR, Result
from etsmc.signals import Signal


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


def run(loop: Loop, config: dict | None = None) -> Result:
    """Run the loop (see module docstring) and return the logged :class:`Result`."""
    n = loop.n_steps + 1
    dt = loop.dt
    log = {name: np.full((n, m), np.nan) for name, m in
           (("q", 3), ("E", 3), ("V", 2), ("s", 2), ("d", 2), ("d_hat", 2), ("r", 2))}
    event_log = np.zeros(n, dtype=bool)
    t_grid = np.arange(n) * dt
    dist = loop.disturbance
    ctrl, obs, trig = loop.controller, loop.observer, loop.trigger
    pc, po, pt = loop.controller_p, loop.observer_p, loop.trigger_p
    x, z, w = loop.controller_x0, loop.observer_z0, loop.trigger_w0
    a, b, c = loop.tableau.a, loop.tableau.b, loop.tableau.c
    q = loop.q0.astype(float).copy()
    V = np.zeros(2)
    E_sent, d_sent = np.zeros(3), np.zeros(2)
    t_last = 0.0
    status, message, last = STATUS_OK, "", n
    for k in range(n):
        t = t_grid[k]
        ref = loop.ref[k]
        E = posture_error(q, ref)
        d_hat, r = obs.estimate(po, z, t, E, ref)
        if k == 0:
            event = True
        else:
            event, w = trig.check(pt, w, t, E, d_hat, E_sent, d_sent)
        if event:
            V, x = ctrl.compute(pc, x, t, t - t_last, E, ref, d_hat)
            E_sent, d_sent, t_last = E, d_hat, t
            if not np.all(np.isfinite(V)) and np.all(np.isfinite(E)) and np.all(np.isfinite(d_hat)):
                log["q"][k], log["E"][k], log["d"][k] = q, E, dist.value(t)
                status = STATUS_SINGULAR
                message = (f"controller {ctrl.name!r} returned a non-finite command at "
                           f"t = {t:.6g} s from finite inputs (input matrix singular)")
                last = k + 1
                break
        log["q"][k], log["E"][k], log["V"][k] = q, E, V
        log["s"][k] = ctrl.surface(pc, x, E, ref)
        log["d"][k] = dist.value(t)
        log["d_hat"][k], log["r"][k] = d_hat, r
        event_log[k] = event
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(V)) and np.all(np.isfinite(d_hat))):
            status, message, last = STATUS_DIVERGED, f"non-finite value at t = {t:.6g} s", k + 1
            break
        if max(abs(E[0]), abs(E[1])) > loop.max_error:
            status = STATUS_DIVERGED
            message = (f"|E_x| or |E_y| exceeded max_error = {loop.max_error:g} m "
                       f"at t = {t:.6g} s")
            last = k + 1
            break
        if k == n - 1:
            break
        q = rk_step(q, V, t, dt, a, b, c, dist.offset, dist.amp, dist.freq, dist.phase)
        z = obs.advance(po, z, t, E, ref, V, dt)
    return Result(t=t_grid[:last], q=log["q"][:last], q_ref=loop.ref[:last, :3].copy(),
                  E=log["E"][:last], V=log["V"][:last], s=log["s"][:last], d=log["d"][:last],
                  d_hat=log["d_hat"][:last], r=log["r"][:last], event=event_log[:last], dt=dt,
                  status=status, message=message, config=config or {})
