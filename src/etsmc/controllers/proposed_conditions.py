"""The rows of ``etsmc check`` for the proposed laws (3.29) and (3.42): Remark 8, Theorem 3 and
their sampled (held) command; and the command bound and gains they contribute to the trigger's
rows (:mod:`etsmc.conditions`).

Functions of the controller record ``ctrl`` and the check context ``ctx``
(:class:`etsmc.conditions.CheckContext`), shared by
:class:`~etsmc.controllers.proposed.ProposedController` and
:class:`~etsmc.controllers.proposed_et.ProposedETController`, whose methods call them. Each
reads its switching gains through ``ctrl.switching_gains(x_m)``: (3.29)'s ``beta``, or
(3.42)'s ``(|E_x_k| + beta_3, beta_2)`` with ``|E_x_k| <= x_m``.
"""

from __future__ import annotations

import math

import numpy as np

from etsmc.conditions import CheckContext, Command, EventGains, Row, fmt, hold_time, pairs, verdict
from etsmc.theory import command_sup, controller_settling, ex_residual_bound


def conditions(ctrl, ctx: CheckContext, note: str = "") -> list[Row]:
    """Remark 8's residual set, then Theorem 3 ((3.29)'s ``beta_i > Gamma_i``, (3.32)'s
    ``K_1``, (3.33)'s ``T_rc``, (3.41)'s ``T_rs``) under each reading of the observer's
    ``ctx.estimation``, and the note that Theorems 3-4 are stated for ``sign``. Without an
    estimation bound only Remark 8 (the observer's row says why). ``note`` follows the gains
    in the rows' text (the event-triggered law's ``beta_1``)."""
    surf = ctx.scenario.surface
    beta = ctrl.switching_gains(0.0)
    x_res = ex_residual_bound(surf, ctx.omega_m)
    rows = [Row("remark8", "Remark 8: residual set of the tracking error", "Remark 8", "-",
                f"|E_x| < {fmt(x_res)} m, |E_y| < xi = {surf.xi:g} after T_c", None,
                values={"x": x_res, "y": surf.xi})]
    if ctx.estimation is None:
        return rows
    res = ctx.estimation.by_reading
    holds, rd = verdict({k: bool(np.all(beta > v[0])) for k, v in res.items()})
    big = ctx.estimation.default[0]
    rows.append(Row("theorem3.beta", "(3.29): beta_i > Gamma_i", "(3.29)",
                    f"beta_i > Gamma_i = {pairs({k: v[0] for k, v in res.items()})}",
                    f"beta = ({beta[0]:g}, {beta[1]:g}){note}", holds,
                    "the switching gain does not dominate the observer's error bound",
                    {"required": big, "actual": beta, **rd}))
    cbs = {k: controller_settling(surf, tuple(beta), ctrl.k, v[1], ctx.s0, float(ctx.E0[1]),
                                  ctx.g if ctx.g > 0.0 else 1.0)  # T_rs replaced below if g = 0
           for k, v in res.items()}
    cb = cbs[next(iter(cbs))]
    holds, rd = verdict({k: v.applies for k, v in cbs.items()})
    rows.append(Row("theorem3.K1", "Theorem 3: K_1 = sqrt(2) min(beta_i - gamma_i) > 0",
                    "(3.32)", f"beta_i > gamma_i = {pairs({k: v[1] for k, v in res.items()})}",
                    f"beta = ({beta[0]:g}, {beta[1]:g}){note}, K_1 = {fmt(cb.K1)}", holds,
                    "a sufficient condition: the reaching-time bound T_rc (3.33) does not apply "
                    "(the loop may still converge)",
                    {"K1": cb.K1, "gamma": ctx.estimation.default[1], **rd,
                     **({"K1_by_reading": {k: v.K1 for k, v in cbs.items()}} if rd else {})}))
    t_rc = {k: v.T_rc for k, v in cbs.items()}
    text = "; ".join(f"{k}: " + (f"T_rc <= {fmt(v)} s" if math.isfinite(v) else
                                 "undefined (K_1 <= 0)") for k, v in t_rc.items())
    rows.append(Row("theorem3.T_rc", "Theorem 3: reaching time", "(3.33)", "K_1 > 0",
                    text if len(t_rc) > 1 else text.partition(": ")[2], None,
                    values={"T_rc": cb.T_rc, **({"T_rc_by_reading": t_rc} if rd else {})}))
    t_rs = cb.T_rs if ctx.g > 0.0 else math.inf
    rows.append(Row("theorem3.T_rs", "Theorem 3: sliding time", "(3.41)", "g > 0",
                    f"T_rs <= {fmt(t_rs)} s (g = {fmt(ctx.g)})" if ctx.g > 0 else
                    "undefined (g = 0, Assumption 1)", None, values={"T_rs": t_rs}))
    if ctrl.switching != "sign":
        rows.append(Row("theorem3.switching", "Theorems 3-4 are stated for sign(s)", "(3.29)",
                        "sign", f"{ctrl.switching} of width {ctrl.switching_width:g}: "
                        "convergence to a layer around s = 0 (deviation D2)", None))
    return rows


def loop_conditions(ctrl, ctx: CheckContext) -> list[Row]:
    """The command held for the trigger's hold ``h`` (:func:`etsmc.conditions.hold_time`; found
    by this project, not in the article): the literal ``sign`` chatters; the boundary layer is
    stable while ``g h < 2``, ``g = beta_i / width + k + k_s^2 exp(lambda_s t)`` up to ``t = T``
    (deviation D2)."""
    h, said = hold_time(ctx.scenario.trigger, ctx.dt)
    beta = ctrl.switching_gains(ctx.x_m)
    if ctrl.switching == "sign":
        amp = beta * h / 2.0
        return [Row("discrete.sign", "Literal sign under a held command", "sampled (3.29)",
                    "a continuous switching function", "sign: the command switches every "
                    f"sample, s chatters with amplitude about beta h / 2 = ({amp[0]:.3g}, "
                    f"{amp[1]:.3g}), {said}", False, "expect chattering of the command and "
                    "of s (deviation D2)", {"amplitude": amp, "hold": h})]
    g_end = beta / ctrl.switching_width + ctrl.k + ctrl.k_s**2 * math.exp(ctrl.lam_s * ctx.T)
    lhs = g_end * h
    ok = bool(np.all(lhs < 2.0))
    base = beta / ctrl.switching_width + ctrl.k  # g without the k_s term
    arg = (2.0 / h - base) / ctrl.k_s**2  # g(t) h = 2 where exp(lambda_s t) = arg
    cross = [0.0 if a <= 1.0 else (math.log(a) / ctrl.lam_s if ctrl.lam_s > 0 else math.inf)
             for a in arg]
    return [Row("discrete.boundary_layer", "Boundary layer stable under sampling",
                "sampled (3.29)", "g h < 2 up to t = T, g = beta_i / width + k + k_s^2 "
                "exp(lambda_s t), h the hold", f"g h = ({lhs[0]:.3g}, {lhs[1]:.3g}) at "
                f"t = {ctx.T:g} s, {said}", ok,
                f"the loop chatters inside the layer from about t = {min(cross):.3g} s",
                {"actual": lhs, "t_cross": cross, "hold": h})]


def command(ctrl, ctx: CheckContext, event_gains: EventGains | None = None) -> Command:
    """The term-by-term bound of the command over the region
    (:func:`etsmc.theory.command_sup`, with ``beta_1`` at ``|E_x_k| = x_m`` for (3.42)) for
    (3.49)'s ``Gamma``, and ``event_gains`` for (3.45)."""
    beta = ctrl.switching_gains(ctx.x_m)
    sup = lambda t: command_sup(
        ctx.scenario.surface, beta1=float(beta[0]), beta2=float(beta[1]), k=ctrl.k,
        k_s=ctrl.k_s, lam_s=ctrl.lam_s, t=t, v_m=ctx.v_m, omega_m=ctx.omega_m,
        omega_dot_m=ctx.omega_dot_m, x_m=ctx.x_m, y_m=ctx.y_m, d_hat_bar=ctx.d_bar)
    return Command(sup, event_gains)
