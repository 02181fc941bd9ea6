"""Experiment 1 (Section 4.1): Tables 2-3 and Figures 1-2, 4-13.

Data: the shipped scenarios ``exp1_case1`` / ``exp1_case2`` and, per controller, the overrides
that turn the scenario into that controller's run. Runner: simulate each, compute metrics, write
``metrics.json``, the tables and the figures.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from etsmc import plots
from etsmc.config import Scenario, load_scenario
from etsmc.experiments import article_values
from etsmc.experiments.claims import claim_check
from etsmc.experiments.tables import comparison_rows, write_ablation, write_tables
from etsmc.metrics import chattering, estimation_metrics, tracking_metrics
from etsmc.result import Result, write_json_atomic, write_text_atomic
from etsmc.simulate import simulate

CASES = {"case1": "exp1_case1", "case2": "exp1_case2"}
CONTROLLERS: dict[str, dict] = {
    "proposed": {},
    "fsmc_do1": {"controller": {"kind": "fsmc"}, "observer": {"kind": "do1"}},
    "fc_do2": {"controller": {"kind": "fc"}, "observer": {"kind": "do2"}},
}
"""The article's three schemes: label -> scenario overrides (``Scenario.replace`` keywords).
The proposed controller uses the shipped scenario; FSMC keeps the literal ``sign`` of (4.1)-(4.3)
and FC is (4.5) as printed (their gains from Section 4.1)."""

ABLATION_CONTROLLERS: dict[str, dict] = {
    "proposed": {},
    "fsmc": {"kind": "fsmc"},
    "fsmc_bl": {"kind": "fsmc", "switching": "boundary_layer", "switching_width": 0.05},
    "fc": {"kind": "fc"},
}
"""Controllers of the ablation; ``fsmc_bl`` is FSMC with the same boundary layer as the proposed
controller (so that the two sliding-mode designs are compared under the same smoothing). Every
other registered controller that says it is a baseline (``baseline = True``, as Kanayama et al.'s
does) joins them with its defaults (:func:`ablation_controllers`)."""
ABLATION_OBSERVERS = ("adaptive", "do1", "do2", "none")

FIGURE_NUMBERS = {"case1": {"position": 4, "errors": 6, "sliding": 8, "inputs": 10,
                            "estimation": 12},
                  "case2": {"position": 5, "errors": 7, "sliding": 9, "inputs": 11,
                            "estimation": 13}}
CAPTIONS = {"position": "Robot position", "errors": "Posture tracking error",
            "sliding": "Sliding variable (FC: its outputs E_x, E_theta)", "inputs": "Control input",
            "estimation": "Disturbance estimation error"}
FIGURES = {"position": plots.figure_position, "errors": plots.figure_errors,
           "sliding": plots.figure_sliding, "inputs": plots.figure_inputs,
           "estimation": plots.figure_estimation_error}


def metric_notes(scenario: Scenario) -> str:
    m = scenario.metrics
    band = (f"|e| <= {m.settle_band:g}" if m.settle_band is not None
            else f"|e| <= {m.settle_fraction:g} x peak |e|")
    return (f"Definitions (not given by the article; `docs/reproduction.md`): IAE = "
            f"integral of |e| over [0, {scenario.simulation.duration:g}] s (trapezoidal); "
            f"MAX = max |e| over t >= {m.steady_start:g} s; settling time = first time after "
            f"which {band} for the rest of the run; energy = (4.9), sum of ||V_k|| dt. "
            f"Step {scenario.simulation.dt:g} s, integrator {scenario.simulation.integrator}, "
            f"switching function of (3.29): {scenario.controller.switching}"
            + (f" (width {scenario.controller.switching_width:g})"
               if scenario.controller.switching != "sign" else "") + ".")


def run_case(case: str, controllers: dict[str, dict] | None = None) -> dict[str, tuple[Scenario, Result]]:
    """Simulate every controller of Experiment 1 on one case."""
    base = load_scenario(CASES[case])
    out = {}
    for label, overrides in (controllers or CONTROLLERS).items():
        sc = base.replace(**overrides) if overrides else base
        out[label] = (sc, simulate(sc))
    return out


def ablation_controllers() -> dict[str, dict]:
    """:data:`ABLATION_CONTROLLERS` and every registered baseline controller (its defaults)."""
    from etsmc.components import kinds

    named = {ctrl.get("kind", "proposed") for ctrl in ABLATION_CONTROLLERS.values()}
    return ABLATION_CONTROLLERS | {kind: {"kind": kind} for kind, cls in kinds("controller").items()
                                   if getattr(cls, "baseline", False) and kind not in named}


def ablation_variants() -> dict[str, dict]:
    """Every ablation controller with every observer: ``"ctrl+obs"`` -> overrides."""
    out = {}
    for c_label, ctrl in ablation_controllers().items():
        for obs in ABLATION_OBSERVERS:
            overrides = {"observer": {"kind": obs}}
            if ctrl:
                overrides["controller"] = ctrl
            out[f"{c_label}+{obs}"] = overrides
    return out


def reproduce(out: Path, log: Callable[[str], None] = print) -> dict:
    """Write ``out/exp1/``: metrics.json, table2/3 (.md, .csv), runs.json, results, figures."""
    directory = Path(out) / "exp1"
    directory.mkdir(parents=True, exist_ok=True)
    published = article_values()["exp1"]
    metrics: dict = {}
    runs: dict = {}
    ablation: dict = {}
    for case, table in (("case1", "table2"), ("case2", "table3")):
        grid = run_case(case, ablation_variants())
        ablation[case] = {label: {**tracking_metrics(res, sc.metrics),
                                  **chattering(res, sc.metrics),
                                  **estimation_metrics(res, sc.metrics),
                                  "status": res.status}
                          for label, (sc, res) in grid.items()}
        runs_case = {"proposed": grid["proposed+adaptive"], "fsmc_do1": grid["fsmc+do1"],
                     "fc_do2": grid["fc+do2"]}
        metrics[case] = {label: tracking_metrics(res, sc.metrics)
                         for label, (sc, res) in runs_case.items()}
        runs[case] = {label: {"status": res.status, "message": res.message,
                              "diagnostics": res.diagnostics}
                      for label, (_, res) in runs_case.items()}
        for label, (_, res) in runs_case.items():
            res.save(directory / "results", f"{case}_{label}")
            if not res.ok:
                log(f"warning: exp1 {case} {label}: {res.status}: {res.message}")
        sc0 = next(iter(runs_case.values()))[0]
        number = 2 if case == "case1" else 3
        write_tables(comparison_rows(metrics[case], published[case]), directory, table,
                     f"Table {number}. Tracking performance in {case.replace('case', 'Case ')} "
                     "(ours beside the article's)", metric_notes(sc0))
        results = {label: res for label, (_, res) in runs_case.items()}  # plots.SCHEMES keys
        for key, fig_fn in FIGURES.items():
            n = FIGURE_NUMBERS[case][key]
            title = f"Figure {n}. {CAPTIONS[key]} in {case.replace('case', 'Case ')}"
            plots.save(fig_fn(results, title), directory / f"figure{n:02d}_{key}_{case}.png")
        plots.save(plots.figure_gains(results, "Adaptive gains r(t) of (3.23) in "
                                          f"{case.replace('case', 'Case ')}"),
                   directory / f"gains_{case}.png")
    write_ablation(ablation, directory)
    write_text_atomic(directory / "claims.md", claim_check(metrics, ablation))
    plots.save(plots.figure_psi(), directory / "figure01_psi.png")
    plots.save(plots.figure_psi(derivative=True), directory / "figure02_psi_derivative.png")
    write_json_atomic(directory / "metrics.json", metrics)
    write_json_atomic(directory / "runs.json", runs)
    log(f"exp1: wrote {directory}")
    return metrics
