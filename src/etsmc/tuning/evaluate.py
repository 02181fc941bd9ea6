"""Scoring one trial: its robustness set run in the compiled batch, then its objective values,
its constraint margins and its metric summary. A trial's evaluation is a function of its
scenario and of the study's ``[tune]`` section alone (:func:`score_trial`, what a worker runs).

Every trial is scored on the same robustness set: runs ``0 .. runs - 1`` of the scenario's
``[montecarlo]`` variations with the study's seed (run ``i`` draws from
``default_rng([seed, i])``: common random numbers across trials), through
:func:`etsmc.montecarlo.run_batch` (the compiled batch; each trial compiles nothing).
"""

from __future__ import annotations

import numpy as np

from etsmc.config import Scenario
from etsmc.tuning.objectives import check_margins, metric_margins, objective_values, summary
from etsmc.tuning.scenario import (
    TuneScenario,
    base_data,
    default_values,
    nominal_values,
    trial_scenario,
)
from etsmc.tuning.spec import TuneSpec


def score(scenario_json: str, runs: int, seed: int) -> np.ndarray:
    """The outcomes of a trial's robustness set (compiled batch, no file written)."""
    from etsmc.montecarlo import run_batch

    return run_batch(scenario_json, 0, runs, seed)[1]


def evaluate(spec: TuneSpec, sc: Scenario, out: np.ndarray) -> dict:
    """Objective values, constraint margins and metric summary of a scored trial: ``values``
    (one per objective), ``margins`` (``<= 0`` holds) and ``summary``."""
    from etsmc.checks import check

    horizon = sc.simulation.duration
    margins = {**check_margins(spec, check(sc)), **metric_margins(spec, out, horizon)}
    return {"values": objective_values(spec, out, horizon), "margins": margins,
            "summary": summary(out, horizon)}


def score_trial(scenario_json: str, spec: TuneSpec) -> dict:
    """The evaluation (:func:`evaluate`) of the trial whose validated scenario is
    ``scenario_json``: what a worker process or a Dask worker runs."""
    sc = Scenario.model_validate_json(scenario_json)
    return evaluate(spec, sc, score(scenario_json, spec.runs, spec.seed))


def reference_points(ts: TuneScenario) -> dict[str, dict]:
    """The scenario's own values ("article") and today's defaults ("defaults") of the tuned
    keys, scored on the same robustness set as the trials."""
    from etsmc.tuning.storage import finite

    points = {"article": nominal_values(ts.scenario, ts.spec)}
    defaults = default_values(ts.scenario, ts.spec)
    if defaults is not None:
        points["defaults"] = defaults
    data = base_data(ts.scenario)
    out = {}
    for name, values in points.items():
        res = score_trial(trial_scenario(data, ts.spec, values).model_dump_json(), ts.spec)
        out[name] = {"params": values, "values": res["values"], "margins": res["margins"],
                     "summary": finite(res["summary"])}
    return out


__all__ = ["evaluate", "reference_points", "score", "score_trial"]
