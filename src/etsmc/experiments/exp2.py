"""Experiment 2 (Section 4.2): event-triggered control, Figures 14-19, under both switching
functions of (3.42), a Zeno check that refines the step, and beyond the article a threshold sweep
against periodic sampling and a channel-fault study (on the default switching).

Data: the shipped scenarios ``exp2_proposed_et`` and ``exp2_nath`` (Nath et al. reconstructed).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from etsmc import plots
from etsmc.checks import check, zeno_bound
from etsmc.components.contract import Context
from etsmc.config import Scenario, load_scenario
from etsmc.experiments import article_values
from etsmc.experiments.tables import csv_text, fmt, markdown_rows
from etsmc.metrics import event_metrics
from etsmc.plant import error_dynamics, posture_error
from etsmc.result import Result, write_text_atomic
from etsmc.simulate import reference_of, simulate
from etsmc.theory import et_gain_bounds

LABELS = {key: plots.SCHEMES[key].name for key in ("proposed_et", "nath_et")}
SWITCHINGS = ("sign", "boundary_layer")
"""The two readings of ``sign(s_k)`` in (3.42): literal, and the boundary layer (deviation D16)."""
DEFAULT_SWITCHING = "boundary_layer"
SWITCHING_WIDTH = 0.05
SWITCHING_NAMES = {"sign": "literal sign", "boundary_layer": f"boundary layer {SWITCHING_WIDTH:g}"}
ZENO_DIVISIONS = (1, 10, 100)
"""Steps of the Zeno study: the scenario's step divided by these."""
ZENO_HORIZON = 10.0
"""Horizon of the Zeno study, s (the smallest intervals of the 60 s runs occur before it)."""
ONE_STEP = 1.5
"""An interval shorter than this many steps is one step."""
CONVERGED = 0.25
"""Relative change of the smallest interval between the two finest steps within which it is
taken as resolved."""
SWEEP = tuple(float(x) for x in np.round(np.logspace(np.log10(0.002), np.log10(0.2), 11), 6))
"""Thresholds of the trade-off study: 11 values over two decades."""
LOSSES = (0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9)
DELAYS = (0, 1, 2, 5, 10, 25, 50, 100)
LOSS_SEEDS = tuple(range(1, 11))
"""Seeds of the packet-loss draws of the channel study (10 realisations per loss rate)."""


def with_switching(sc: Scenario, switching: str) -> Scenario:
    """``sc`` with the switching function of its controller set to ``switching`` (width 0.05)."""
    return sc.replace(**{"controller.switching": switching,
                         "controller.switching_width": SWITCHING_WIDTH})


def scenarios(switching: str) -> tuple[Scenario, Scenario]:
    """The proposed ET and Nath et al. scenarios, both under ``switching``."""
    return (with_switching(load_scenario("exp2_proposed_et"), switching),
            with_switching(load_scenario("exp2_nath"), switching))


def steady_window(sc: Scenario, res: Result) -> np.ndarray:
    return res.t >= sc.metrics.steady_start - 1e-12


def et_metrics(sc: Scenario, res: Result) -> dict:
    """One scheme's entry of ``exp2/metrics.json`` under one switching choice."""
    late = steady_window(sc, res)
    ev = event_metrics(res)
    return {"max_abs_error": {name: float(np.max(np.abs(res.E[late, i])))
                              for i, name in enumerate(("E_x", "E_y", "E_theta"))},
            "max_input": {"v": float(np.max(np.abs(res.V[:, 0]))),
                          "omega": float(np.max(np.abs(res.V[:, 1])))},
            "events": ev["events"], "inter_event": ev["inter_event"]}


def position_error(sc: Scenario, res: Result) -> float:
    """Steady-state position error ``max_{t >= steady_start} sqrt(E_x^2 + E_y^2)``."""
    late = steady_window(sc, res)
    return float(np.max(np.hypot(res.E[late, 0], res.E[late, 1])))


def initial_rate_ceiling(sc: Scenario) -> dict:
    """A ceiling on any inter-event bound ``delta / Gamma`` of (3.49), from the scenario alone.

    (3.51) asks ``Gamma >= sup_t (|E_x'| + w |E_y'| + |E_theta'| + |d_hat_1'| + |d_hat_2'|)``
    with ``w = 2 lambda omega_m alpha_3 / xi^2`` of (3.43). At ``t = 0`` the first three rates
    follow from the initial error (2.2), the first command of (3.42) and ``d(0)`` through (2.4),
    so every valid ``Gamma`` is at least ``Gamma_0 = |E_x'(0)| + w |E_y'(0)| + |E_theta'(0)|``
    and ``delta / Gamma <= delta / Gamma_0``, whatever bounds are chosen.
    """
    surf, ctrl, obs, trig = sc.surface, sc.controller, sc.observer, sc.trigger
    dt = sc.simulation.dt
    ref0 = reference_of(sc).sample(np.array([0.0]))[0]
    E0 = posture_error(tuple(sc.robot.initial_pose), ref0)
    ctx = Context.of(sc, E0=np.array(E0), ref0=ref0)
    z0 = obs.initial_state(ctx)
    d_hat0, _ = obs.estimate(obs.pack(ctx), z0, 0.0, E0, ref0, dt, np.empty_like(z0))
    V0, _, _ = ctrl.compute(ctrl.pack(ctx), ctrl.initial_state(ctx), 0.0, dt, E0, ref0, d_hat0)
    d0 = sc.disturbance.signal().value(0.0)
    rates = error_dynamics(E0, (float(V0[0]), float(V0[1])), (float(d0[0]), float(d0[1])),
                           float(ref0[3]), float(ref0[4]))
    gamma0 = abs(rates[0]) + trig.weight(surf) * abs(rates[1]) + abs(rates[2])
    return {"Gamma_0": float(gamma0), "ceiling": trig.delta / float(gamma0)}


def a_priori_bound(sc: Scenario) -> dict:
    """The bound (3.49) from a priori quantities (:func:`etsmc.checks.zeno_bound`: ``Gamma``
    (3.51) over the region of Assumption 2, command bounded on a grid), with the ceiling of
    :func:`initial_rate_ceiling`. Nothing here is measured on a run."""
    z = zeno_bound(sc)
    return {"Gamma": float(z["Gamma"]), "bound": float(z["bound"]), "v_bar": float(z["v_bar"]),
            "omega_bar": float(z["omega_bar"]), **initial_rate_ceiling(sc)}


def zeno_verdict(rows: list[dict], bound: float | None = None) -> tuple[str, str]:
    """Verdict on "no Zeno behaviour" (Theorem 5) from the smallest inter-event interval at
    successively finer steps, and on (3.49) where the finest step resolves ``bound``.

    ``rows`` run from the coarsest to the finest step, each with ``dt``, ``min_interval`` (s)
    and ``finished`` (the run reached its horizon). "not confirmed" when a run stopped early,
    when the smallest interval at the finest step is one step (below :data:`ONE_STEP` steps: it
    shrinks with the step, the simulation shows no positive lower bound) or when it still
    changes by more than :data:`CONVERGED` between the two finest steps; "does not hold" when
    the finest step is below ``bound`` (the a priori ``delta / Gamma``) and an interval is
    shorter than it; "holds" otherwise (a positive lower bound, resolved by the step).
    """
    if len(rows) < 2:
        return "not confirmed", "a single step cannot show a lower bound"
    coarse, fine = rows[-2], rows[-1]
    if not all(r["finished"] for r in rows) or not np.isfinite(fine["min_interval"]):
        return "not confirmed", "a run stopped early or had fewer than two events"
    steps = fine["min_interval"] / fine["dt"]
    if steps < ONE_STEP:
        return ("not confirmed", f"the smallest interval is one step at the finest step "
                f"({fmt(fine['dt'])} s): it shrinks with the step, no positive lower bound shows")
    change = abs(coarse["min_interval"] - fine["min_interval"]) / fine["min_interval"]
    if change > CONVERGED:
        return ("not confirmed", f"the smallest interval still changes by {change:.0%} between "
                f"steps {fmt(coarse['dt'])} and {fmt(fine['dt'])} s")
    text = (f"the smallest interval stays at {fmt(fine['min_interval'])} s ({steps:.0f} steps "
            f"of {fmt(fine['dt'])} s; {change:.0%} change from step {fmt(coarse['dt'])} s)")
    if bound is not None and fine["dt"] < bound:
        if fine["min_interval"] < bound:
            return "does not hold", f"{text}, below the a priori (3.49) {fmt(bound)} s"
        text += f", above the a priori (3.49) {fmt(bound)} s"
    return "holds", f"{text}: a positive lower bound, resolved by the step"


def zeno_study(sc: Scenario, divisions: tuple[int, ...] = ZENO_DIVISIONS,
               horizon: float = ZENO_HORIZON) -> dict:
    """Smallest inter-event interval of ``sc`` at its step divided by each of ``divisions``,
    over the first ``horizon`` seconds, beside the a priori bound (3.49) and the step.

    Returns ``{"bound", "bound_below_step", "ceiling_below_step", "rows", "verdict",
    "reason"}`` (verdict by
    :func:`zeno_verdict`).
    """
    rows = []
    for div in divisions:
        dt = sc.simulation.dt / div
        run = sc.replace(**{"simulation.dt": dt,
                            "simulation.duration": min(horizon, sc.simulation.duration)})
        res = simulate(run)
        times = res.t[res.event]
        gaps = np.diff(times)
        i = int(np.argmin(gaps)) if gaps.size else 0
        gap = float(gaps[i]) if gaps.size else float("nan")
        rows.append({"dt": dt, "duration": run.simulation.duration, "events": int(times.size),
                     "min_interval": gap, "min_steps": gap / dt, "at": float(times[i]),
                     "one_step_intervals": int(np.sum(gaps < ONE_STEP * dt)),
                     "status": res.status, "finished": bool(res.finished)})
    bound = a_priori_bound(sc)
    verdict, reason = zeno_verdict(rows, bound["bound"])
    return {"bound": bound, "bound_below_step": bool(bound["bound"] < sc.simulation.dt),
            "ceiling_below_step": bool(bound["ceiling"] < sc.simulation.dt),
            "rows": rows, "verdict": verdict, "reason": reason}


def sweep(log: Callable[[str], None]) -> list[dict]:
    """Transmissions against steady-state error: both ET rules over :data:`SWEEP`, and periodic
    sampling of the proposed controller at each proposed-ET run's average rate; both schemes
    under the default switching (:data:`DEFAULT_SWITCHING`)."""
    rows = []
    base_p, base_n = scenarios(DEFAULT_SWITCHING)
    for thr in SWEEP:
        for label, sc in (("proposed_et", base_p.replace(**{"trigger.delta": thr})),
                          ("nath_et", base_n.replace(**{"trigger.rho": thr}))):
            res = simulate(sc)
            ev = event_metrics(res)
            rows.append({"scheme": label, "threshold": thr, "events": ev["events"],
                         "position_error": position_error(sc, res),
                         "E_theta_error": float(np.max(np.abs(res.E[steady_window(sc, res), 2]))),
                         "status": res.status})
            if label == "proposed_et":
                period = sc.simulation.duration / max(ev["events"] - 1, 1)
                sp = sc.replace(trigger={"kind": "periodic", "period": period})
                rp = simulate(sp)
                rows.append({"scheme": "periodic", "threshold": period,
                             "events": event_metrics(rp)["events"],
                             "position_error": position_error(sp, rp),
                             "E_theta_error": float(np.max(np.abs(rp.E[steady_window(sp, rp), 2]))),
                             "status": rp.status})
        log(f"  sweep threshold {thr:g}: done")
    return rows


COMPARABLE = 1.1
"""Error ratio within which the sweep calls the two schemes comparable: the large-threshold end
of the sweep moves by tens of percent under rounding-level changes (``docs/reproduction.md``),
so a few percent either way is not a win."""


def sweep_verdict(rows: list[dict]) -> str:
    """Compare event triggering with periodic sampling at equal transmissions."""
    et = [r for r in rows if r["scheme"] == "proposed_et"]
    per = [r for r in rows if r["scheme"] == "periodic"]
    ratio = [b["position_error"] / a["position_error"] for a, b in zip(et, per, strict=True)]
    won = [a["events"] for a, q in zip(et, ratio, strict=True) if q > COMPARABLE]
    lost = [a["events"] for a, q in zip(et, ratio, strict=True) if q < 1.0 / COMPARABLE]
    tied = [a["events"] for a, q in zip(et, ratio, strict=True)
            if 1.0 / COMPARABLE <= q <= COMPARABLE]
    text = (f"At equal average transmission rates, the proposed event-triggered rule has a "
            f"steady-state position error more than {COMPARABLE:g}x smaller than periodic "
            f"sampling in {len(won)} of {len(et)} sweep points (periodic / event-triggered error "
            f"ratio from {min(ratio):.2g} to {max(ratio):.2g}).")
    if won:
        text += f" Event triggering wins at {min(won)}-{max(won)} transmissions."
    if lost:
        text += f" Periodic sampling wins at {', '.join(map(str, sorted(lost)))}."
    if tied:
        text += f" They are within {COMPARABLE:g}x at {', '.join(map(str, sorted(tied)))}."
    return text


def channel_study(log) -> list[dict]:
    """The proposed ET loop under packet loss and under a fixed delay (beyond the article), with
    the default switching (:data:`DEFAULT_SWITCHING`).

    Each loss rate is run with the loss seeds :data:`LOSS_SEEDS` (which packets are lost is
    random), and the row gives the median of the events, losses and position error with the
    position error's range: a single realisation at a high loss rate is not a measurement, its
    error varies by a factor of 2 or more from seed to seed. A delay is deterministic: one run.
    """
    base = scenarios(DEFAULT_SWITCHING)[0]
    rows = []

    def row(loss, delay, runs):
        errs = np.array([position_error(sc, res) if res.finished else np.nan for sc, res in runs])
        statuses = [res.status for _, res in runs]
        evs = [event_metrics(res) for _, res in runs]
        finite = errs[np.isfinite(errs)]
        return {"loss": loss, "delay_steps": delay, "runs": len(runs),
                "events": float(np.median([e["events"] for e in evs])),
                "lost": float(np.median([e["lost"] for e in evs])),
                "position_error": float(np.median(finite)) if finite.size else float("nan"),
                "position_error_min": float(finite.min()) if finite.size else float("nan"),
                "position_error_max": float(finite.max()) if finite.size else float("nan"),
                "status": "ok" if set(statuses) == {"ok"} else ", ".join(
                    f"{statuses.count(st)} of {len(runs)} {st}" for st in sorted(set(statuses)))}

    for loss in LOSSES:
        seeds = LOSS_SEEDS if loss > 0.0 else LOSS_SEEDS[:1]
        runs = []
        for seed in seeds:
            sc = base.replace(**{"channel.loss": loss, "channel.seed": seed})
            runs.append((sc, simulate(sc)))
        rows.append(row(loss, 0, runs))
    for delay in DELAYS[1:]:
        sc = base.replace(**{"channel.delay_steps": delay})
        rows.append(row(0.0, delay, [(sc, simulate(sc))]))
    log("  channel study: done")
    return rows


def gain_check(sc: Scenario, res: Result) -> dict:
    """(3.45) evaluated with the bounds seen on the run (after 10 s) and Theorem 1's gammas, and
    the floors of ``beta_2``, ``beta_3`` that hold whatever the bounds (``gamma = x_m = y_m = 0``:
    ``2 k_s + delta`` and ``2 k_s``)."""
    from etsmc.theory import b_bound, observer_error_bound

    late = res.t >= 10.0
    x_m, y_m = (float(v) for v in np.max(np.abs(res.E[late, :2]), axis=0))
    omega_m = sc.trigger.omega_m
    gam = observer_error_bound(sc.surface, sc.observer, b_bound(sc.surface, omega_m, x_m, y_m))
    c = sc.controller
    b = et_gain_bounds(sc.surface, v_m=0.7, omega_m=omega_m, omega_dot_m=0.0, x_m=x_m, y_m=y_m,
                       k_s=c.k_s, delta=sc.trigger.delta, gamma1=float(gam[0]),
                       gamma2=float(gam[1]), ex_k=0.0, beta1=c.beta3, beta2=c.beta2,
                       beta3=c.beta3)
    return {"x_m": x_m, "y_m": y_m, "gamma": [float(g) for g in gam],
            "beta1_min_at_Ex0": b.beta1_min, "beta2_min": b.beta2_min, "beta3_min": b.beta3_min,
            "beta2_floor": 2.0 * c.k_s + sc.trigger.delta, "beta3_floor": 2.0 * c.k_s,
            "satisfied": {k: bool(v) for k, v in b.satisfied.items()}}


def a_priori_gains(sc: Scenario) -> dict:
    """(3.45) from the a priori bounds of :func:`etsmc.checks.check` (nothing from a run):
    ``{row key: {"required", "actual", "holds"}}`` for the rows ``theorem4.*``."""
    return {r.key: {"required": float(r.values["required"]), "actual": float(r.values["actual"]),
                    "holds": bool(r.holds)}
            for r in check(sc).rows if r.key.startswith("theorem4.")}


def run_choice(switching: str, directory: Path, log: Callable[[str], None]) -> tuple[dict, dict,
                                                                                      dict]:
    """Both schemes and continuous control under ``switching``: ``(metrics, analysis, results)``."""
    sc_p, sc_n = scenarios(switching)
    sc_c = sc_p.replace(trigger={"kind": "every_step"})
    runs = {"proposed_et": (sc_p, simulate(sc_p)), "nath_et": (sc_n, simulate(sc_n)),
            "continuous": (sc_c, simulate(sc_c))}
    for label, (_, res) in runs.items():
        res.save(directory / "results", f"{label}_{switching}")
        if not res.ok:
            log(f"warning: exp2 {label} ({switching}): {res.status}: {res.message}")
    (_, res_p), (_, res_n), (_, res_c) = runs.values()
    metrics = {"proposed_et": et_metrics(sc_p, res_p), "nath_et": et_metrics(sc_n, res_n),
               "continuous": {"events": event_metrics(res_c)["events"]}}
    analysis = {"zeno_3_49": zeno_study(sc_p), "gain_conditions_3_45": a_priori_gains(sc_p),
                "gain_conditions_3_45_run_bounds": gain_check(sc_p, res_p),
                "continuous_max_abs_error": et_metrics(sc_c, res_c)["max_abs_error"],
                "lost": {"proposed_et": int(res_p.lost.sum()), "nath_et": int(res_n.lost.sum())},
                "max_abs_E_theta_whole_run": {k: float(np.max(np.abs(r.E[:, 2])))
                                              for k, (_, r) in runs.items()}}
    return metrics, analysis, {"proposed_et": res_p, "nath_et": res_n}  # plots.SCHEMES keys


FIGURES = ((14, "position", plots.figure_position, "Robot position"),
           (15, "errors", plots.figure_errors, "Robot posture tracking error"),
           (16, "sliding", plots.figure_sliding, "Sliding variable (Nath et al.: reconstructed surface)"),
           (17, "inputs", plots.figure_inputs, "Control input"),
           (18, "intervals", plots.figure_intervals, "Time between two triggering executions"),
           (19, "events", plots.figure_event_count, "Triggered times"))


def reproduce(out: Path, log: Callable[[str], None] = print) -> dict:
    """Write ``out/exp2/``: metrics.json and analysis.json (keyed by switching choice), table,
    claims and Zeno study for both choices, Figures 14-19 per choice, trade-off and channel
    studies (default choice)."""
    directory = Path(out) / "exp2"
    directory.mkdir(parents=True, exist_ok=True)
    published = article_values()["exp2"]
    metrics, extra = {}, {}
    for sw in SWITCHINGS:
        metrics[sw], extra[sw], results = run_choice(sw, directory, log)
        for n, key, figure, title in FIGURES:
            plots.save(figure(results, f"Figure {n}. {title}, {SWITCHING_NAMES[sw]}"),
                       directory / f"figure{n}_{key}_{sw}.png")
    write_text_atomic(directory / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    write_text_atomic(directory / "analysis.json", json.dumps(extra, indent=2) + "\n")
    sc_p = scenarios(DEFAULT_SWITCHING)[0]
    write_text_atomic(directory / "table.md", table(metrics, published, sc_p))
    write_text_atomic(directory / "zeno.md", zeno_table(extra, sc_p))
    write_text_atomic(directory / "claims.md", claim_check(metrics, extra))

    rows = sweep(log)
    write_text_atomic(directory / "tradeoff.csv", csv_text(rows))
    verdict = sweep_verdict(rows)
    write_text_atomic(directory / "tradeoff.md", "# Transmissions against steady-state error\n\n"
                      f"Both schemes with the default switching ({SWITCHING_NAMES[DEFAULT_SWITCHING]}"
                      f"). Thresholds: {', '.join(f'{v:g}' for v in SWEEP)} (delta for the "
                      "proposed rule, rho for Nath's); periodic sampling of the proposed controller "
                      "at each proposed-ET run's average rate. Position error: max "
                      f"sqrt(E_x^2 + E_y^2) over t >= {sc_p.metrics.steady_start:g} s.\n\n"
                      f"{verdict}\n\n" + markdown_rows(rows))
    plots.save(plots.figure_tradeoff(rows, "Transmissions against steady-state error, "
                                     f"{SWITCHING_NAMES[DEFAULT_SWITCHING]}",
                                     article=article_points(published),
                                     duration=sc_p.simulation.duration),
               directory / "tradeoff.png")
    ch = channel_study(log)
    write_text_atomic(directory / "channel.csv", csv_text(ch))
    write_text_atomic(directory / "channel.md", "# Proposed ET loop under channel faults\n\n"
                      f"Default switching ({SWITCHING_NAMES[DEFAULT_SWITCHING]}). Packet loss "
                      "(independent per transmission; each rate run with loss "
                      f"seeds {LOSS_SEEDS[0]}-{LOSS_SEEDS[-1]}: median events, losses and "
                      "position error, and the error's range over the seeds) and a fixed delay "
                      f"in steps of {sc_p.simulation.dt:g} s (one run each). Position error as in "
                      "the trade-off study, over the runs that finished (status ok, or degraded: "
                      "finished with the tracking error outside Remark 8's set).\n\n" + markdown_rows(ch))
    log(f"exp2: wrote {directory}")
    return metrics


def article_points(published: dict) -> dict:
    """The article's operating points for the trade-off figure: ``{scheme: (transmissions,
    position error, label)}``; the error is ``hypot`` of its max ``|E_x|``, ``|E_y|`` (it gives no
    position error: this bounds it from above)."""
    out = {}
    for scheme, what in (("proposed_et", r"proposed ET, $\delta = 0.02$"),
                         ("nath_et", "Nath et al.")):
        p = published.get(scheme, {})
        err = p.get("max_abs_error", {})
        if "events" in p and "E_x" in err and "E_y" in err:
            out[scheme] = (p["events"], float(np.hypot(err["E_x"], err["E_y"])),
                           f"article, {what}: {p['events']} transmissions "
                           r"(error: hypot of its max $|E_x|$, $|E_y|$)")
    return out


GAIN_NAMES = {"theorem4.beta1.0": "beta_1 at E_x_k = 0", "theorem4.beta1.x_m": "beta_1 at "
              "abs(E_x_k) = x_m", "theorem4.beta2": "beta_2", "theorem4.beta3": "beta_3"}
"""Names of the (3.45) rows of :func:`etsmc.checks.check` (no ``|``: they go in Markdown cells)."""


def _verdict(flags: list[bool]) -> str:
    return "holds" if all(flags) else ("partly" if any(flags) else "does not hold")


def claim_rows(metrics: dict, extra: dict) -> list[tuple[str, str, str]]:
    """``(claim, verdict, our numbers)`` for each claim of Section 4.2 under one switching
    choice (``metrics`` and ``extra`` of that choice)."""
    p, n = metrics["proposed_et"], metrics["nath_et"]
    errs = ("E_x", "E_y", "E_theta")
    ratio = {e: n["max_abs_error"][e] / p["max_abs_error"][e] for e in errs}
    gains, zeno = extra["gain_conditions_3_45"], extra["zeno_3_49"]
    run = extra["gain_conditions_3_45_run_bounds"]
    cont = extra["continuous_max_abs_error"]["E_x"]
    steps = ", ".join(f"{fmt(r['min_interval'])} s at dt {fmt(r['dt'])}" for r in zeno["rows"])
    return [
        ("Higher tracking accuracy than Nath et al. (max abs errors)",
         _verdict([ratio[e] > 1 for e in errs]),
         ", ".join(f"{e}: {fmt(p['max_abs_error'][e])} vs {fmt(n['max_abs_error'][e])} "
                   f"({ratio[e]:.2g}x)" for e in errs)),
        ("Nath et al. triggers less often", _verdict([n["events"] < p["events"]]),
         f"{p['events']} vs {n['events']} events"),
        ("Nath et al. has the longer maximum inter-event interval",
         _verdict([n["inter_event"]["max"] > p["inter_event"]["max"]]),
         f"{fmt(p['inter_event']['max'])} vs {fmt(n['inter_event']['max'])} s"),
        ("Smaller maximum control inputs than Nath et al.",
         _verdict([p["max_input"][k] < n["max_input"][k] for k in ("v", "omega")]),
         f"v {fmt(p['max_input']['v'])} vs {fmt(n['max_input']['v'])} m/s, omega "
         f"{fmt(p['max_input']['omega'])} vs {fmt(n['max_input']['omega'])} rad/s"),
        ("Fewer transmissions than continuous control, at a larger steady-state error",
         _verdict([p["events"] < metrics["continuous"]["events"], p["max_abs_error"]["E_x"] > cont]),
         f"{p['events']} vs {metrics['continuous']['events']} transmissions; max E_x "
         f"{fmt(p['max_abs_error']['E_x'])} vs {fmt(cont)}"),
        ("No Zeno behaviour (Theorem 5): a positive lower bound on the inter-event time",
         zeno["verdict"],
         f"smallest interval {steps} (first {fmt(zeno['rows'][0]['duration'])} s): "
         f"{zeno['reason']}; (3.49) at most {fmt(zeno['bound']['ceiling'])} s for any Gamma"),
        ("The chosen gains satisfy (3.45)", _verdict([g["holds"] for g in gains.values()]),
         "a priori (etsmc check): " + "; ".join(
             f"{GAIN_NAMES.get(k, k)} = {fmt(g['actual'])} vs >= {fmt(g['required'])}"
             for k, g in gains.items())
         + f"; whatever the bounds, beta_2 >= {fmt(run['beta2_floor'])} and beta_3 >= "
         f"{fmt(run['beta3_floor'])}"),
    ]


def claim_check(metrics: dict, extra: dict) -> str:
    """Each claim of Section 4.2 tested on our numbers, one verdict column per switching choice
    (Nath et al. as reconstructed, under the same switching as the proposed controller)."""
    per = {sw: claim_rows(metrics[sw], extra[sw]) for sw in metrics}
    names = [SWITCHING_NAMES.get(sw, sw) for sw in per]
    head = ("# Experiment 2: claim check\n\nNumbers are ours, proposed ET vs Nath et al. "
            "(reconstruction), both schemes under the same switching function; a claim about "
            "Nath et al. can only be as good as the reconstruction.\n\n| Claim (Section 4.2) | "
            + " | ".join(f"Verdict, {m}" for m in names) + " | "
            + " | ".join(f"Our numbers, {m}" for m in names) + " |\n"
            + "|---" * (1 + 2 * len(names)) + "|\n")
    lines = []
    for i, (claim, _, _) in enumerate(next(iter(per.values()))):
        lines.append(f"| {claim} | " + " | ".join(rows[i][1] for rows in per.values()) + " | "
                     + " | ".join(rows[i][2] for rows in per.values()) + " |\n")
    return head + "".join(lines)


def table(metrics: dict, published: dict, sc: Scenario) -> str:
    """Markdown table of Experiment 2 under both switching choices, beside the article's."""
    sws = list(metrics)
    names = [SWITCHING_NAMES.get(sw, sw) for sw in sws]
    ap, an = published["proposed_et"], published["nath_et"]
    lines = ["# Experiment 2: event-triggered control (ours beside the article's)\n",
             f"Step {sc.simulation.dt:g} s, threshold delta = {sc.trigger.delta:g}; max abs error "
             f"over t >= {sc.metrics.steady_start:g} s; max input over the whole run; events "
             "include the sample at t = 0. Each column runs both schemes (and continuous "
             "control) under the switching function named; Nath et al. is our reconstruction "
             "(the article does not give it).\n",
             "| Quantity | " + " | ".join(f"Proposed ET, {m}" for m in names) + " | (article) | "
             + " | ".join(f"Nath et al., {m}" for m in names) + " | (article) |",
             "|---" * (3 + 2 * len(sws)) + "|"]

    def row(name, get, art_p, art_n):
        return (f"| {name} | " + " | ".join(get(metrics[sw]["proposed_et"]) for sw in sws)
                + f" | {art_p} | " + " | ".join(get(metrics[sw]["nath_et"]) for sw in sws)
                + f" | {art_n} |")

    for err in ("E_x", "E_y", "E_theta"):
        lines.append(row(f"max abs {err}", lambda m, e=err: fmt(m["max_abs_error"][e]),
                         fmt(ap["max_abs_error"][err]), fmt(an["max_abs_error"][err])))
    lines.append(row("max v (m/s)", lambda m: fmt(m["max_input"]["v"]),
                     fmt(ap["max_input"]["v"]), "-"))
    lines.append(row("max omega (rad/s)", lambda m: fmt(m["max_input"]["omega"]),
                     fmt(ap["max_input"]["omega"]), "-"))
    lines.append(row("events", lambda m: str(m["events"]), ap["events"], an["events"]))
    for key in ("min", "mean", "max"):
        lines.append(row(f"inter-event {key} (s)", lambda m, k=key: fmt(m["inter_event"][k]),
                         fmt(ap["inter_event_max"]) if key == "max" else "-",
                         fmt(an["inter_event_max"]) if key == "max" else "-"))
    lines.append("| continuous transmissions | "
                 + " | ".join(str(metrics[sw]["continuous"]["events"]) for sw in sws)
                 + f" | {published['continuous']['events']} |" + " |" * (len(sws) + 1))
    return "\n".join(lines) + "\n"


def zeno_table(extra: dict, sc: Scenario) -> str:
    """Markdown of the Zeno study (:func:`zeno_study`) for each switching choice."""
    lines = ["# Experiment 2: inter-event times at finer steps (Theorem 5, (3.49))\n",
             f"The proposed ET scenario rerun at its step {sc.simulation.dt:g} s divided by "
             f"{', '.join(map(str, ZENO_DIVISIONS))}, over the first "
             f"{min(ZENO_HORIZON, sc.simulation.duration):g} s; one-step intervals: shorter "
             f"than {ONE_STEP:g} steps.\n",
             "| switching | step (s) | events | smallest interval (s) | in steps | starts at t (s)"
             " | one-step intervals | status |", "|---|---|---|---|---|---|---|---|"]
    for sw, ex in extra.items():
        for r in ex["zeno_3_49"]["rows"]:
            lines.append(f"| {SWITCHING_NAMES.get(sw, sw)} | {fmt(r['dt'])} | {r['events']} | "
                         f"{fmt(r['min_interval'])} | {r['min_steps']:.1f} | {fmt(r['at'])} | "
                         f"{r['one_step_intervals']} | {r['status']} |")
    lines.append("")
    for sw, ex in extra.items():
        z = ex["zeno_3_49"]
        b = z["bound"]
        below = {True: "below", False: "not below"}
        lines.append(f"- {SWITCHING_NAMES.get(sw, sw)}: (3.49) from a priori bounds "
                     f"(etsmc.checks): delta / Gamma = {fmt(b['bound'])} s (Gamma = "
                     f"{fmt(b['Gamma'])}, command bounds |v| <= {fmt(b['v_bar'])} m/s, |omega| <= "
                     f"{fmt(b['omega_bar'])} rad/s), {below[z['bound_below_step']]} the step "
                     f"{sc.simulation.dt:g} s; any valid Gamma is at least the rate sum at t = 0, "
                     f"{fmt(b['Gamma_0'])}, so no choice of bounds gives more than "
                     f"{fmt(b['ceiling'])} s ({below[z['ceiling_below_step']]} the step). "
                     f"Verdict: {z['verdict']}: {z['reason']}.")
    return "\n".join(lines) + "\n"
