"""The rows of ``etsmc check`` for the article's trigger (3.43)-(3.44): the weight's
``omega_m``, Theorem 4's gain conditions (3.45) on the event-triggered law (3.42), and Theorem
5's inter-event bound (3.49).

Functions of the trigger record ``trig`` and the check context ``ctx``
(:class:`etsmc.conditions.CheckContext`): Theorem 4 reads the observer's ``ctx.estimation`` and
the controller's ``ctx.command.event_gains``, (3.49) the controller's ``ctx.command.sup``
(:func:`etsmc.checks.zeno_bound`).
"""

from __future__ import annotations

import math

from etsmc.conditions import CheckContext, EventGains, Row, fmt, verdict
from etsmc.theory import BETA1_BOUND, BETA1_READINGS, et_gain_bounds


def conditions(trig, ctx: CheckContext) -> list[Row]:
    """``trigger.omega_m`` (3.43); Theorem 4 (3.45) when the controller contributes (3.42)'s
    gains and the observer an estimation bound (``theorem4.undefined`` when ``omega_m = 0``);
    Theorem 5 (3.49)."""
    from etsmc.checks import zeno_bound

    sc = ctx.scenario
    rows = [Row("trigger.omega_m", "(3.43): weight uses omega_m >= sup |omega_r|", "(3.43)",
                f"trigger.omega_m >= {fmt(ctx.omega_m)} rad/s", f"omega_m = {trig.omega_m:g}",
                trig.omega_m >= ctx.omega_m,
                "the weight of E_y in (3.43) is smaller than Theorem 4 assumes",
                {"required": ctx.omega_m, "actual": trig.omega_m})]
    gains = None if ctx.command is None else ctx.command.event_gains
    if gains is not None and ctx.estimation is not None and ctx.omega_m <= 0.0:
        rows.append(Row("theorem4.undefined", "Theorem 4: gain conditions", "(3.45)",
                        "omega_m > 0", "omega_m = 0: (3.45) divides by omega_m, its bounds are "
                        "undefined (Assumption 1 fails)", None))
    elif gains is not None and ctx.estimation is not None:
        rows += theorem4_rows(trig, ctx, gains)
    z = zeno_bound(sc, ctx.bounds, ctx.command)
    informative = z["bound"] >= ctx.dt
    how = ("upper bound over the region" if z["method"] == "bound"
           else "grid estimate, not a bound: Theorem 5 is stated for (3.42)")
    rows.append(Row("theorem5.zeno", "Theorem 5: inter-event lower bound", "(3.49)",
                    f"delta / Gamma >= dt = {ctx.dt:g} s to say anything here",
                    f"delta / Gamma = {z['bound']:.3g} s (a priori Gamma = {z['Gamma']:.4g}, "
                    f"{how}, command over t in [0, {ctx.T:g}] s; at t = 0 only: "
                    f"{z['Gamma_t0']:.4g})"
                    + ("" if informative else ": below one step, the bound says nothing about "
                       "this discretisation"),
                    (True if informative else None) if z["method"] == "bound" else None,
                    values=z))
    return rows


def theorem4_rows(trig, ctx: CheckContext, gains: EventGains) -> list[Row]:
    """(3.45) under each reading of Theorem 1's ``Gamma`` (the observer's ``ctx.estimation``)
    and of ``beta_1``'s ``beta_3``, for (3.42)'s ``gains``."""
    surf = ctx.scenario.surface
    res = ctx.estimation.by_reading
    rows = []
    ends = {}  # {(gamma reading, |E_x_k|): ETGainBounds}
    for g_read, (_, gam) in res.items():
        for ex_k in (0.0, ctx.x_m):
            ends[g_read, ex_k] = et_gain_bounds(
                surf, v_m=ctx.v_m, omega_m=ctx.omega_m, omega_dot_m=ctx.omega_dot_m,
                x_m=ctx.x_m, y_m=ctx.y_m, k_s=gains.k_s, delta=trig.delta,
                gamma1=float(gam[0]), gamma2=float(gam[1]), ex_k=ex_k,
                beta1=ex_k + gains.beta3, beta2=gains.beta2, beta3=gains.beta3)
    first = next(iter(res))
    # (3.42)'s beta_1 = |E_x_k| + beta_3 and (3.45)'s bound {...} delta + beta_3 (reading A) are
    # both affine in |E_x_k|: they meet only where |E_x_k| >= A delta / (1 - slope)
    slope = (ends[first, ctx.x_m].beta1_min - ends[first, 0.0].beta1_min) / ctx.x_m
    e_star = ((ends[first, 0.0].beta1_min - gains.beta3) / (1.0 - slope) if slope < 1.0
              else math.inf)
    why = (f"under reading A (beta_1 = |E_x_k| + beta_3 against {{...}} delta + the same "
           f"beta_3) the condition holds only for |E_x_k| >= {fmt(e_star)} m, whatever beta_3; "
           "under reading B (the proof's Case 1) raise beta_3 above its bound by {...} delta: "
           "Theorem 4's stability guarantee does not apply")
    for ex_k in (0.0, ctx.x_m):
        req = {}
        verdicts = {}
        for g_read in res:
            eb = ends[g_read, ex_k]
            for b_read in BETA1_READINGS:  # "B" first: the default
                need = eb.beta1_min_B if b_read == BETA1_BOUND else eb.beta1_min
                key = f"{g_read}, {b_read}" if len(res) > 1 else b_read
                req[key] = need
                verdicts[key] = ex_k + gains.beta3 >= need
        holds, rd = verdict(verdicts)
        default = next(iter(req))
        others = "".join(f" [{k}: {fmt(v)}]" for k, v in list(req.items())[1:])
        rows.append(Row(f"theorem4.beta1.{'0' if ex_k == 0 else 'x_m'}",
                        f"Theorem 4: beta_1 at |E_x_k| = {ex_k:.3g}", "(3.45)",
                        f"beta_1 >= {fmt(req[default])}{others}",
                        f"beta_1 = |E_x_k| + beta_3 = {ex_k + gains.beta3:.4g}", holds, why,
                        {"required": req[default], "actual": ex_k + gains.beta3,
                         "E_x_min": e_star, "required_by_reading": req, **rd}))
    for name, attr, gain in (("beta2", "beta2_min", gains.beta2),
                             ("beta3", "beta3_min", gains.beta3)):
        req = {g_read: getattr(ends[g_read, 0.0], attr) for g_read in res}
        holds, rd = verdict({k: gain >= v for k, v in req.items()})
        others = "".join(f" [{k}: {fmt(v)}]" for k, v in list(req.items())[1:])
        rows.append(Row(f"theorem4.{name}", f"Theorem 4: {name.replace('beta', 'beta_')}",
                        "(3.45)", f"{name.replace('beta', 'beta_')} >= {fmt(req[first])}"
                        f"{others}", f"{name.replace('beta', 'beta_')} = {gain:g}", holds,
                        "a sufficient condition: Theorem 4's stability guarantee does not apply",
                        {"required": req[first], "actual": gain,
                         **({"required_by_reading": req} if rd else {}), **rd}))
    return rows
