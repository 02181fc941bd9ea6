"""Scoring one trial: its robustness set run in the compiled batch, then its objective values,
its constraint margins and its metric summary. A trial's evaluation is a function of its
scenario and of the study's ``[tune]`` section alone (:func:`score_trial`, what a worker runs).

Every trial is scored on the same robustness set: runs ``0 .. runs - 1`` of the scenario's
``[montecarlo]`` variations with the study's seed (run ``i`` draws from
``default_rng([seed, i])``: common random numbers across trials), through
:func:`etsmc.montecarlo.run_batch` (the compiled batch; each trial compiles nothing).

The rows of ``etsmc check`` a study constrains (``[tune] checks``) are evaluated on the trial's
nominal scenario and on the scenario of every run of its robustness set: a run's initial pose
and disturbance give it its own Assumption 2 region and disturbance bounds, on which Theorems
1-4 are stated. A trial meets a row only if the row holds in all of them
(:func:`etsmc.tuning.objectives.draws_margins`). The runs' varied sections are the same for
every trial (common random numbers): their texts are made once per study and process
(:func:`_draw_sections`), and each run's scenario is the trial's with those sections in place.
"""

from __future__ import annotations

import json

import numpy as np

from etsmc.config import Scenario
from etsmc.tuning.objectives import (
    draws_failing,
    draws_margins,
    metric_margins,
    objective_values,
    summary,
)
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


_DRAWS: dict[str, tuple[dict[str, str], ...]] = {}
"""The runs' varied sections (:func:`robustness_scenarios`), by what they depend on."""


def robustness_scenarios(sc: Scenario, runs: int, seed: int) -> list[Scenario]:
    """The scenario of each run ``0 .. runs - 1`` of ``sc``'s robustness set (none without
    ``[montecarlo]`` variations: the set is the nominal run)."""
    from etsmc.montecarlo import sample

    if not sc.montecarlo.vary:
        return []
    data = json.loads(sc.model_dump_json())
    sections = sorted({v.key.split(".")[0] for v in sc.montecarlo.vary})
    # a run's sections depend on the variations, the sections they set and the reference's
    # start (a disc of poses around it): keyed by these only, trials share them
    key = json.dumps([runs, seed, {name: data[name] for name in
                                   (*sections, "montecarlo", "reference")}], sort_keys=True)
    texts = _DRAWS.get(key)
    if texts is None:
        texts = tuple({name: json.dumps(sample(sc, data, run, seed)[0][name])
                       for name in sections} for run in range(runs))
        if len(_DRAWS) >= 8:  # a process serves one study at a time
            _DRAWS.clear()
        _DRAWS[key] = texts
    return [sc.with_sections(**run) for run in texts]


def check_reports(spec: TuneSpec, sc: Scenario) -> list:
    """``etsmc check`` of the trial's nominal scenario and of each run of its robustness set
    (none when the study constrains no check row)."""
    from etsmc.checks import check

    if not spec.checks:
        return []
    return [check(s) for s in (sc, *robustness_scenarios(sc, spec.runs, spec.seed))]


def evaluate(spec: TuneSpec, sc: Scenario, out: np.ndarray, reports: list) -> dict:
    """Objective values, constraint margins and metric summary of a scored trial: ``values``
    (one per objective), ``margins`` (``<= 0`` holds) and ``summary`` (with, for each
    constrained check row, in how many of the ``reports`` it fails: ``fails:check.<key>``)."""
    horizon = sc.simulation.duration
    margins = {**draws_margins(spec, reports), **metric_margins(spec, out, horizon)}
    fails = {f"fails:{k}": float(n) for k, n in draws_failing(spec, reports).items()}
    return {"values": objective_values(spec, out, horizon), "margins": margins,
            "summary": {**summary(out, horizon), **fails}}


def score_trial(scenario_json: str, spec: TuneSpec) -> dict:
    """The evaluation (:func:`evaluate`) of the trial whose validated scenario is
    ``scenario_json``: what a worker process or a Dask worker runs."""
    sc = Scenario.model_validate_json(scenario_json)
    return evaluate(spec, sc, score(scenario_json, spec.runs, spec.seed), check_reports(spec, sc))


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


__all__ = ["check_reports", "evaluate", "reference_points", "robustness_scenarios", "score",
           "score_trial"]
