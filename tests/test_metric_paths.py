"""Every metric means the same on every path: a single run (``etsmc.simulate`` then
``etsmc.metrics.run_metrics``), the Monte Carlo batch (which ``etsmc montecarlo`` and every tuning
trial run), and the robot loop (``etsmc.Tracker`` stepping the plant).

Over every shipped scenario and drawn ones across the schema: the batch row of each run equals the
single run of the same draw for every metric of :data:`etsmc.metrics.METRICS` (to 1e-9 relative,
a settling time to one step), and the status agrees. The 50-scenario draw is in the long tier.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from strategies import scenarios

import etsmc
from etsmc.config import ScenarioError
from etsmc.metrics import METRICS, M, run_metrics
from etsmc.montecarlo import (
    COL_METRICS,
    COL_STATUS,
    STATUS_DEGRADED,
    MonteCarloError,
    _listify,
    check_variations,
    run_batch,
    sample,
)
from etsmc.plant import posture_error
from etsmc.result import Result

STATUS_CODES = {"ok": (0,), "diverged": (1, 2), "singular": (3,), "degraded": (STATUS_DEGRADED,)}
"""The batch's status codes of each status of a single run."""
RUNS = 3


def with_study(data: dict, radius: float = 0.3) -> dict:
    """``data`` with a small Monte Carlo study: the initial pose drawn in a disc around the
    reference's start (every scenario has one), so that the runs differ."""
    return {**data, "montecarlo": {"vary": [{"key": "robot.initial_pose", "dist": "disc_pose",
                                             "radius": radius, "low": -0.5, "high": 0.5}]}}


def agree(single: dict, row: np.ndarray, dt: float, where: str) -> None:
    """Each metric of the batch's ``row`` is the single run's (``None`` is ``nan``)."""
    for i, m in enumerate(METRICS):
        want = math.nan if single[m.key] is None else float(single[m.key])
        got = float(row[i])
        if math.isnan(want) or math.isnan(got):
            assert math.isnan(want) and math.isnan(got), (where, m.key, got, want)
        elif m.key.startswith("settling_time"):
            assert abs(got - want) <= dt * (1 + 1e-9), (where, m.key, got, want)
        else:
            assert got == pytest.approx(want, rel=1e-9, abs=1e-300), (where, m.key, got, want)


def compare_paths(sc: etsmc.Scenario, seed: int = 3, runs: int = RUNS) -> int:
    """Run ``sc``'s study through the batch and each run alone; the number of runs compared."""
    check_variations(sc, sc.name)
    _, out = run_batch(sc.model_dump_json(), 0, runs, seed)
    base = _listify(sc.model_dump(mode="json"))
    for run in range(runs):
        data, _ = sample(sc, base, run, seed)
        run_sc = etsmc.Scenario.model_validate({k: v for k, v in data.items()
                                                if k != "montecarlo"})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = etsmc.simulate(run_sc)
        where = f"{sc.name} run {run}"
        assert out[run, COL_STATUS] in STATUS_CODES[res.status], (where, res.status, res.message)
        agree(run_metrics(res, run_sc.metrics), out[run, COL_METRICS:], run_sc.simulation.dt,
              where)
    return runs


SHIPPED = [name for name in etsmc.shipped_scenarios() if name != "mujoco_circle"]


@pytest.mark.parametrize("name", SHIPPED)
def test_batch_row_is_the_single_run_on_every_shipped_scenario(name):
    sc = etsmc.load_scenario(name)
    if not sc.montecarlo.vary:
        sc = sc.model_validate(with_study(sc.model_dump(mode="json")))
    data = sc.model_dump(mode="json")
    short = min(sc.simulation.duration, 8.0)  # the paths, not the horizon, are under test
    data["simulation"]["duration"] = short
    data["metrics"]["steady_start"] = min(data["metrics"]["steady_start"], short / 2)
    assert compare_paths(etsmc.Scenario.model_validate(data)) == RUNS


def test_random_stages_draw_per_run_and_agree_on_both_paths():
    """A noisy, lossy scenario: each run of a study sees its own noise and losses (so the
    metrics differ between runs that share every other input), and both paths agree."""
    sc = etsmc.load_scenario("exp2_proposed_et").replace(**{
        "simulation.duration": 4.0, "metrics.steady_start": 2.0, "channel.loss": 0.2,
        "sensor": {"kind": "noisy", "noise_std": [0.002, 0.002, 0.001]},
        "montecarlo": {"vary": [{"key": "controller.k", "dist": "uniform", "low": 1.0,
                                 "high": 1.0}]}})
    compare_paths(sc, runs=4)
    _, out = run_batch(sc.model_dump_json(), 0, 4, 0)
    iae = out[:, COL_METRICS + M.iae_x]
    assert len(set(iae.tolist())) == 4  # four realisations, not one
    common = sc.replace(**{"montecarlo.common_noise": True})
    _, same = run_batch(common.model_dump_json(), 0, 4, 0)
    assert len(set(same[:, COL_METRICS + M.iae_x].tolist())) == 1  # common random numbers


@settings(max_examples=10, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=scenarios(max_steps=2000))
def test_batch_row_is_the_single_run_on_drawn_scenarios(data):
    _drawn(data)


@pytest.mark.slow
@settings(max_examples=50, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=scenarios(max_steps=4000))
def test_batch_row_is_the_single_run_on_50_drawn_scenarios(data):
    _drawn(data)


def _drawn(data: dict) -> None:
    data = {**data, "simulation": {**data["simulation"], "on_violation": "warn"}}
    try:
        sc = etsmc.Scenario.model_validate(with_study(data))
        check_variations(sc, "drawn")
    except (ScenarioError, MonteCarloError, ValueError):
        return  # a drawn scenario that cannot be a study (e.g. a reference that cannot start)
    compare_paths(sc)


# --------------------------------------------------------------------------- the robot loop

def test_tracker_loop_gives_the_single_run_metrics():
    """The robot loop (``etsmc.Tracker`` stepping the plant) logs what ``etsmc.simulate`` logs:
    the metrics of the applied command, the errors, the transmissions and the observer agree to
    1e-9 (the commanded command is not part of a tracker's output)."""
    from test_online import closed_loop

    sc = etsmc.load_scenario("exp2_proposed_et").replace(**{
        "simulation.duration": 3.0, "metrics.steady_start": 1.5,
        "actuator": {"kind": "limited", "v_max": 1.0, "accel_max": 4.0}})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = etsmc.simulate(sc)
    log = closed_loop(sc)
    ref = res.q_ref
    E = np.array([posture_error(tuple(q), tuple(r) + (0.0,) * 4)
                  for q, r in zip(log["q"], ref, strict=True)])
    online = Result(t=res.t, q=log["q"], q_ref=ref, E=E, V=log["V_applied"],
                    V_applied=log["V_applied"], s=log["s"], d=res.d, d_hat=log["d_hat"],
                    r=res.r, event=log["event"], lost=log["lost"], dt=res.dt)
    single = run_metrics(res, sc.metrics)
    got = run_metrics(online, sc.metrics)
    commanded = {"energy", "peak_v", "peak_omega", "time_saturated", "saturated_fraction",
                 "tv_v", "tv_omega", "r_end_1", "r_end_2"}  # need V or r, not in a Command
    for m in METRICS:
        if m.key in commanded:
            continue
        want, have = single[m.key], got[m.key]
        if want is None:
            assert have is None, m.key
        else:
            assert have == pytest.approx(want, rel=1e-9, abs=1e-12), m.key
    assert single["time_saturated"] > 0.0  # the limits acted: the applied command was compared


def test_the_docs_metric_table_is_the_registry():
    """``docs/metrics.md`` prints every metric as the registry declares it."""
    from pathlib import Path

    from etsmc.metrics.registry import markdown_table

    page = (Path(__file__).parents[1] / "docs" / "metrics.md").read_text(encoding="utf-8")
    assert markdown_table() in page
