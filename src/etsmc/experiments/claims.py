"""The claim check of Experiment 1: each claim of Section 4.1 tested on our numbers.

Verdicts are computed, not written by hand: a claim *holds* if it is true in both cases,
*partly* if in one, *does not hold* if in neither.
"""

from __future__ import annotations

import math

from etsmc.experiments.tables import fmt

BASELINES = ("fsmc_do1", "fc_do2")


def _verdict(per_case: list[bool]) -> str:
    n = sum(per_case)
    return "holds" if n == len(per_case) else ("partly" if n else "does not hold")


def _worst_if_missing(x: float | None) -> float:
    """A metric that does not exist (an error that never settles: ``None``) ranks last."""
    return math.inf if x is None else x


def _smallest(metrics: dict, err: str, key: str) -> bool:
    ours = _worst_if_missing(metrics["proposed"][err][key])
    return all(ours < _worst_if_missing(metrics[b][err][key]) for b in BASELINES)


def claim_check(metrics: dict, ablation: dict) -> str:
    """Markdown table: claim, verdict, our numbers (Case 1; Case 2)."""
    cases = list(metrics)
    rows = []

    def nums(fn) -> str:
        return "; ".join(f"{c}: {fn(c)}" for c in cases)

    def trio(err, key):
        return lambda c: " / ".join(fmt(metrics[c][k][err][key])
                                    for k in ("proposed", *BASELINES))

    rows.append(("Faster convergence in E_x (settling time)",
                 _verdict([_smallest(metrics[c], "E_x", "settling_time") for c in cases]),
                 nums(trio("E_x", "settling_time")) + " s"))
    for key, name in (("max", "MAX"), ("iae", "IAE")):
        for err in ("E_x", "E_y"):
            rows.append((f"Smallest {name} in {err}",
                         _verdict([_smallest(metrics[c], err, key) for c in cases]),
                         nums(trio(err, key))))
    rows.append(("No advantage in E_theta (not the smallest IAE)",
                 _verdict([not _smallest(metrics[c], "E_theta", "iae") for c in cases]),
                 nums(trio("E_theta", "iae"))))
    rows.append(("Lowest control energy (4.9)",
                 _verdict([all(metrics[c]["proposed"]["energy"] < metrics[c][b]["energy"]
                               for b in BASELINES) for c in cases]),
                 nums(lambda c: " / ".join(fmt(metrics[c][k]["energy"])
                                           for k in ("proposed", *BASELINES)))))
    rows.append(("FSMC chatters, the proposed controller does not (TV of omega, rad/s^2)",
                 _verdict([ablation[c]["fsmc+do1"]["tv_omega"]
                           > 10 * ablation[c]["proposed+adaptive"]["tv_omega"] for c in cases]),
                 nums(lambda c: f"{fmt(ablation[c]['proposed+adaptive']['tv_omega'])} vs "
                                f"{fmt(ablation[c]['fsmc+do1']['tv_omega'])}")))
    rows.append(("Do1 chatters (TV of d_hat_2 with the proposed controller, 1/s^2)",
                 _verdict([ablation[c]["proposed+do1"]["tv_dhat_2"]
                           > 10 * ablation[c]["proposed+adaptive"]["tv_dhat_2"] for c in cases]),
                 nums(lambda c: f"adaptive {fmt(ablation[c]['proposed+adaptive']['tv_dhat_2'])}"
                                f", Do1 {fmt(ablation[c]['proposed+do1']['tv_dhat_2'])}"
                                f", Do2 {fmt(ablation[c]['proposed+do2']['tv_dhat_2'])}")))

    def most_accurate(c):
        a = ablation[c]
        return all(a["proposed+adaptive"][k] < a[f"proposed+{o}"][k]
                   for o in ("do1", "do2") for k in ("est_err_1", "est_err_2"))

    rows.append(("The proposed observer is the most accurate (max abs(d - d_hat), t >= 30 s)",
                 _verdict([most_accurate(c) for c in cases]),
                 nums(lambda c: " / ".join(
                     f"({fmt(ablation[c][f'proposed+{o}']['est_err_1'])}, "
                     f"{fmt(ablation[c][f'proposed+{o}']['est_err_2'])})"
                     for o in ("adaptive", "do1", "do2")))))
    def beats_smoothed_fsmc(c):
        a = ablation[c]
        return all(_worst_if_missing(a["proposed+adaptive"][err][key])
                   < _worst_if_missing(a["fsmc_bl+adaptive"][err][key])
                   for err in ("E_x", "E_y") for key in ("settling_time", "iae", "max"))

    rows.append(("Beyond the article: the proposed surface beats FSMC's under the same boundary "
                 "layer and observer (E_x, E_y settling, IAE, MAX)",
                 _verdict([beats_smoothed_fsmc(c) for c in cases]),
                 nums(lambda c: "E_x settling {} vs {} s, IAE {} vs {}, MAX {} vs {}".format(
                     *(fmt(ablation[c][v]["E_x"][k]) for k in ("settling_time", "iae", "max")
                       for v in ("proposed+adaptive", "fsmc_bl+adaptive"))))))
    head = ("# Experiment 1: claim check\n\n"
            "Numbers are ours, listed as proposed / FSMC+Do1 / FC+Do2 unless stated; observers "
            "compared under the proposed controller (adaptive / Do1 / Do2). Verdict: holds in "
            "both cases, partly (one case), does not hold (neither).\n\n"
            "| Claim (Section 4.1) | Verdict | Our numbers |\n|---|---|---|\n")
    return head + "".join(f"| {a} | {b} | {c} |\n" for a, b, c in rows)
