"""Experiment 2 (Section 4.2): event-triggered control, Figures 14-19, and beyond the article a
threshold sweep against periodic sampling and a channel-fault study.

Data: the shipped scenarios ``exp2_proposed_et`` and ``exp2_nath`` (Nath et al. reconstructed).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from etsmc import plots
from etsmc.config import Scenario, load_scenario
from etsmc.experiments import article_values
from etsmc.experiments.tables import fmt
from etsmc.metrics import event_metrics
from etsmc.result import Result, write_text_atomic
from etsmc.simulate import simulate
from etsmc.theory import et_gain_bounds, inter_event_bound

LABELS = {"proposed_et": "Proposed ET (3.42)-(3.44)", "nath_et": "Nath et al. (reconstruction)"}
SWEEP = tuple(float(x) for x in np.round(np.logspace(np.log10(0.002), np.log10(0.2), 11), 6))
"""Thresholds of the trade-off study: 11 values over two decades."""
LOSSES = (0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9)
DELAYS = (0, 1, 2, 5, 10, 25, 50, 100)
LOSS_SEEDS = tuple(range(1, 11))
"""Seeds of the packet-loss draws of the channel study (10 realisations per loss rate)."""


def steady_window(sc: Scenario, res: Result) -> np.ndarray:
    return res.t >= sc.metrics.steady_start - 1e-12


def et_metrics(sc: Scenario, res: Result) -> dict:
    """One entry of ``exp2/metrics.json`` (shape fixed by the issue)."""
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


def sweep(log: Callable[[str], None]) -> list[dict]:
    """Transmissions against steady-state error: both ET rules over :data:`SWEEP`, and periodic
    sampling of the proposed controller at each proposed-ET run's average rate."""
    rows = []
    base_p, base_n = load_scenario("exp2_proposed_et"), load_scenario("exp2_nath")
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
    """The proposed ET loop under packet loss and under a fixed delay (beyond the article).

    Each loss rate is run with the loss seeds :data:`LOSS_SEEDS` (which packets are lost is
    random), and the row gives the median of the events, losses and position error with the
    position error's range: a single realisation at a high loss rate is not a measurement, its
    error varies by a factor of 2 or more from seed to seed. A delay is deterministic: one run.
    """
    base = load_scenario("exp2_proposed_et")
    rows = []

    def row(loss, delay, runs):
        errs = np.array([position_error(sc, res) if res.ok else np.nan for sc, res in runs])
        ok = sum(res.ok for _, res in runs)
        evs = [event_metrics(res) for _, res in runs]
        finite = errs[np.isfinite(errs)]
        return {"loss": loss, "delay_steps": delay, "runs": len(runs),
                "events": float(np.median([e["events"] for e in evs])),
                "lost": float(np.median([e["lost"] for e in evs])),
                "position_error": float(np.median(finite)) if finite.size else float("nan"),
                "position_error_min": float(finite.min()) if finite.size else float("nan"),
                "position_error_max": float(finite.max()) if finite.size else float("nan"),
                "status": "ok" if ok == len(runs) else f"{len(runs) - ok} of {len(runs)} diverged"}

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


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _md(rows: list[dict]) -> str:
    keys = list(rows[0])
    return ("| " + " | ".join(keys) + " |\n" + "|---" * len(keys) + "|\n"
            + "".join("| " + " | ".join(v if isinstance(v, str) else fmt(v) for v in r.values())
                      + " |\n" for r in rows))


def gain_check(sc: Scenario, res: Result) -> dict:
    """(3.45) evaluated with the bounds seen on the run (after 10 s) and Theorem 1's gammas."""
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
            "satisfied": {k: bool(v) for k, v in b.satisfied.items()}}


def reproduce(out: Path, log: Callable[[str], None] = print) -> dict:
    """Write ``out/exp2/``: metrics.json, table, Figures 14-19, trade-off and channel studies."""
    directory = Path(out) / "exp2"
    directory.mkdir(parents=True, exist_ok=True)
    published = article_values()["exp2"]
    sc_p, sc_n = load_scenario("exp2_proposed_et"), load_scenario("exp2_nath")
    res_p, res_n = simulate(sc_p), simulate(sc_n)
    sc_c = sc_p.replace(trigger={"kind": "every_step"})
    res_c = simulate(sc_c)
    for label, res in (("proposed_et", res_p), ("nath_et", res_n), ("continuous", res_c)):
        res.save(directory / "results", label)
        if not res.ok:
            log(f"warning: exp2 {label}: {res.status}: {res.message}")
    metrics = {"proposed_et": et_metrics(sc_p, res_p), "nath_et": et_metrics(sc_n, res_n),
               "continuous": {"events": event_metrics(res_c)["events"]}}
    write_text_atomic(directory / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    zeno = inter_event_bound(res_p, sc_p.surface, sc_p.trigger.delta, sc_p.trigger.omega_m)
    extra = {"inter_event_bound_3_49": zeno, "gain_conditions_3_45": gain_check(sc_p, res_p),
             "continuous_max_abs_error": et_metrics(sc_c, res_c)["max_abs_error"],
             "lost": {"proposed_et": int(res_p.lost.sum()), "nath_et": int(res_n.lost.sum())}}
    write_text_atomic(directory / "analysis.json", json.dumps(extra, indent=2) + "\n")
    write_text_atomic(directory / "table.md", table(metrics, published, zeno, sc_p))

    results = {LABELS["proposed_et"]: res_p, LABELS["nath_et"]: res_n}
    plots.save(plots.figure_position(results, "Figure 14. Robot position"),
               directory / "figure14_position.png")
    plots.save(plots.figure_errors(results, "Figure 15. Robot posture tracking error"),
               directory / "figure15_errors.png")
    plots.save(plots.figure_sliding(results, "Figure 16. Sliding variable (Nath: reconstructed "
                                             "surface)"), directory / "figure16_sliding.png")
    plots.save(plots.figure_inputs(results, "Figure 17. Control input"),
               directory / "figure17_inputs.png")
    plots.save(plots.figure_intervals(results, "Figure 18. Time between two triggering "
                                               "executions"), directory / "figure18_intervals.png")
    plots.save(plots.figure_event_count(results, "Figure 19. Triggered times"),
               directory / "figure19_events.png")

    rows = sweep(log)
    write_text_atomic(directory / "tradeoff.csv", _csv(rows))
    verdict = sweep_verdict(rows)
    write_text_atomic(directory / "tradeoff.md", "# Transmissions against steady-state error\n\n"
                      f"Thresholds: {', '.join(f'{v:g}' for v in SWEEP)} (delta for the proposed "
                      "rule, rho for Nath's); periodic sampling of the proposed controller at each "
                      "proposed-ET run's average rate. Position error: max sqrt(E_x^2 + E_y^2) over "
                      f"t >= {sc_p.metrics.steady_start:g} s.\n\n{verdict}\n\n" + _md(rows))
    plots.save(plots.figure_tradeoff(rows, "Transmissions against steady-state error"),
               directory / "tradeoff.png")
    ch = channel_study(log)
    write_text_atomic(directory / "channel.csv", _csv(ch))
    write_text_atomic(directory / "channel.md", "# Proposed ET loop under channel faults\n\n"
                      "Packet loss (independent per transmission; each rate run with loss "
                      f"seeds {LOSS_SEEDS[0]}-{LOSS_SEEDS[-1]}: median events, losses and "
                      "position error, and the error's range over the seeds) and a fixed delay "
                      "in steps of "
                      "0.002 s (one run each). Position error as in the trade-off study, over the "
                      "runs that did not diverge.\n\n"
                      + _md(ch))
    write_text_atomic(directory / "claims.md", claim_check(metrics, extra))
    log(f"exp2: wrote {directory}")
    return metrics


def claim_check(metrics: dict, extra: dict) -> str:
    """Each claim of Section 4.2 tested on our numbers (Nath et al. as reconstructed)."""
    p, n = metrics["proposed_et"], metrics["nath_et"]
    errs = ("E_x", "E_y", "E_theta")
    ratio = {e: n["max_abs_error"][e] / p["max_abs_error"][e] for e in errs}
    gains = extra["gain_conditions_3_45"]

    def verdict(flags):
        return "holds" if all(flags) else ("partly" if any(flags) else "does not hold")

    rows = [
        ("Higher tracking accuracy than Nath et al. (max abs errors)",
         verdict([ratio[e] > 1 for e in errs]),
         ", ".join(f"{e}: {fmt(p['max_abs_error'][e])} vs {fmt(n['max_abs_error'][e])} "
                   f"({ratio[e]:.2g}x)" for e in errs)),
        ("Nath et al. triggers less often", verdict([n["events"] < p["events"]]),
         f"{p['events']} vs {n['events']} events"),
        ("Nath et al. has the longer maximum inter-event interval",
         verdict([n["inter_event"]["max"] > p["inter_event"]["max"]]),
         f"{fmt(p['inter_event']['max'])} vs {fmt(n['inter_event']['max'])} s"),
        ("Smaller maximum control inputs than Nath et al.",
         verdict([p["max_input"][k] < n["max_input"][k] for k in ("v", "omega")]),
         f"v {fmt(p['max_input']['v'])} vs {fmt(n['max_input']['v'])} m/s, omega "
         f"{fmt(p['max_input']['omega'])} vs {fmt(n['max_input']['omega'])} rad/s"),
        ("Fewer transmissions than continuous control, at a larger steady-state error",
         verdict([p["events"] < metrics["continuous"]["events"],
                  p["max_abs_error"]["E_x"] > extra["continuous_max_abs_error"]["E_x"]]),
         f"{p['events']} vs {metrics['continuous']['events']} transmissions; max E_x "
         f"{fmt(p['max_abs_error']['E_x'])} vs {fmt(extra['continuous_max_abs_error']['E_x'])}"),
        ("No Zeno behaviour (Theorem 5): smallest interval >= one step and >= (3.49)",
         verdict([p["inter_event"]["min"] > 0,
                  p["inter_event"]["min"] >= extra["inter_event_bound_3_49"]["bound"]]),
         f"smallest {fmt(p['inter_event']['min'])} s, bound delta/Gamma "
         f"{fmt(extra['inter_event_bound_3_49']['bound'])} s"),
        ("The chosen gains satisfy (3.45)", verdict(list(gains["satisfied"].values())),
         f"beta_1 = 3 + abs(E_x) vs >= {fmt(gains['beta1_min_at_Ex0'])} at E_x = 0; beta_2 = 2 vs "
         f">= {fmt(gains['beta2_min'])}; beta_3 = 3 vs >= {fmt(gains['beta3_min'])}"),
    ]
    head = ("# Experiment 2: claim check\n\nNumbers are ours, proposed ET vs Nath et al. "
            "(reconstruction); a claim about Nath et al. can only be as good as the "
            "reconstruction.\n\n| Claim (Section 4.2) | Verdict | Our numbers |\n|---|---|---|\n")
    return head + "".join(f"| {a} | {b} | {c} |\n" for a, b, c in rows)


def table(metrics: dict, published: dict, zeno: dict, sc: Scenario) -> str:
    """Markdown table of Experiment 2, ours beside the article's."""
    p, n = metrics["proposed_et"], metrics["nath_et"]
    ap, an = published["proposed_et"], published["nath_et"]
    lines = ["# Experiment 2: event-triggered control (ours beside the article's)\n",
             f"Step {sc.simulation.dt:g} s, threshold delta = {sc.trigger.delta:g}; max abs error "
             f"over t >= {sc.metrics.steady_start:g} s; max input over the whole run; events "
             "include the sample at t = 0. Nath et al. is our reconstruction (the article does "
             "not give it).\n",
             "| Quantity | Proposed ET (ours) | (article) | Nath et al., reconstruction (ours) | "
             "(article) |", "|---|---|---|---|---|"]
    for err in ("E_x", "E_y", "E_theta"):
        lines.append(f"| max abs {err} | {fmt(p['max_abs_error'][err])} | "
                     f"{fmt(ap['max_abs_error'][err])} | {fmt(n['max_abs_error'][err])} | "
                     f"{fmt(an['max_abs_error'][err])} |")
    lines.append(f"| max v (m/s) | {fmt(p['max_input']['v'])} | {fmt(ap['max_input']['v'])} | "
                 f"{fmt(n['max_input']['v'])} | - |")
    lines.append(f"| max omega (rad/s) | {fmt(p['max_input']['omega'])} | "
                 f"{fmt(ap['max_input']['omega'])} | {fmt(n['max_input']['omega'])} | - |")
    lines.append(f"| events | {p['events']} | {ap['events']} | {n['events']} | {an['events']} |")
    for key in ("min", "mean", "max"):
        lines.append(f"| inter-event {key} (s) | {fmt(p['inter_event'][key])} | "
                     f"{fmt(ap['inter_event_max']) if key == 'max' else '-'} | "
                     f"{fmt(n['inter_event'][key])} | "
                     f"{fmt(an['inter_event_max']) if key == 'max' else '-'} |")
    lines.append(f"| continuous transmissions | {metrics['continuous']['events']} | "
                 f"{published['continuous']['events']} | | |")
    lines.append(f"\nLower bound (3.49) on the inter-event time, evaluated on the run: "
                 f"delta / Gamma = {fmt(zeno['bound'])} s (Gamma = {fmt(zeno['Gamma'])}); "
                 f"smallest observed interval {fmt(p['inter_event']['min'])} s.\n")
    return "\n".join(lines) + "\n"
