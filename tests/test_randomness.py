"""Randomness belongs to the run (:mod:`etsmc.randomness`): a stream per random stage of a run's
seed, a seed per Monte Carlo run unless the study asks for common noise, and the robot loop's and
the Gymnasium environment's seeds reaching the noise."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import etsmc
from etsmc.config import ScenarioError
from etsmc.metrics import M, run_metrics
from etsmc.montecarlo import COL_METRICS, SEED_COLUMN, input_columns, run_batch
from etsmc.randomness import STREAMS, generator, run_seed
from etsmc.simulate import build_loop

NOISY = {"sensor": {"kind": "noisy", "noise_std": [0.01, 0.01, 0.005]}, "channel.loss": 0.3,
         "simulation.duration": 2.0, "metrics.steady_start": 1.0}


def noisy(**more):
    return etsmc.load_scenario("exp1_case1").replace(**NOISY, **more)


def test_streams_are_distinct_and_seeded_by_the_run():
    assert len(set(STREAMS.values())) == len(STREAMS)
    a = generator(5, "sensor").standard_normal(4)
    assert np.array_equal(a, generator(5, "sensor").standard_normal(4))  # reproducible
    assert not np.array_equal(a, generator(6, "sensor").standard_normal(4))  # the run's seed
    assert not np.array_equal(a, generator(5, "sensor", 1).standard_normal(4))  # the stage's
    assert not np.array_equal(generator(5, "channel").random(4),
                              generator(5, "sensor").random(4))  # a stream each


def test_a_runs_seed_picks_its_noise_and_losses():
    lp0, lp0b, lp1 = (build_loop(noisy(**{"simulation.seed": s})) for s in (0, 0, 1))
    assert np.array_equal(lp0.noise, lp0b.noise) and np.array_equal(lp0.lost, lp0b.lost)
    assert not np.array_equal(lp0.noise, lp1.noise) and not np.array_equal(lp0.lost, lp1.lost)
    assert lp0.lost.mean() == pytest.approx(0.3, abs=0.05)
    # a quiet sensor and a perfect channel draw nothing
    quiet = build_loop(etsmc.load_scenario("exp1_case1"))
    assert quiet.noise.shape == (1, 3) and not quiet.lost.any()


def test_each_monte_carlo_run_sees_its_own_realisation_unless_asked():
    sc = noisy(montecarlo={"vary": [{"key": "controller.k", "dist": "uniform", "low": 1.0,
                                     "high": 1.0}]})
    assert input_columns(sc)[-1] == SEED_COLUMN
    inputs, out = run_batch(sc.model_dump_json(), 0, 5, 7)
    seeds = [row[-1] for row in inputs]
    assert seeds == [run_seed(7, i) for i in range(5)] and len(set(seeds)) == 5
    assert all(isinstance(s, int) and 0 <= s < 2**53 for s in seeds)
    iae = out[:, COL_METRICS + M.iae_x]
    assert len(set(iae.tolist())) == 5  # independent realisations, the same inputs otherwise
    # a run of the table repeats with etsmc.simulate at its seed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = etsmc.simulate(noisy(**{"simulation.seed": seeds[3]}))
    assert run_metrics(again, sc.metrics)["iae_x"] == iae[3]
    common = sc.replace(**{"montecarlo.common_noise": True})
    assert SEED_COLUMN not in input_columns(common)
    _, same = run_batch(common.model_dump_json(), 0, 5, 7)
    assert len(set(same[:, COL_METRICS + M.iae_x].tolist())) == 1


def test_common_noise_without_a_random_stage_is_refused_in_one_line():
    with pytest.raises(ScenarioError) as exc:
        etsmc.load_scenario("mc_exp1_robustness").replace(**{"montecarlo.common_noise": True})
    msg = str(exc.value)
    assert "montecarlo.common_noise" in msg and "sensor.noise_std" in msg \
        and "channel.loss" in msg and "\n" not in msg


def test_tracker_reset_seed_reaches_the_noise():
    sc = noisy()
    tr = etsmc.Tracker.from_scenario(sc)

    def first_errors(tracker, n=20):
        lp = build_loop(sc)
        return [tracker.step(k * lp.dt, tuple(lp.q0)).E for k in range(n)]

    a = first_errors(tr)
    tr.reset()
    assert first_errors(tr) == a  # the same seed, the same noise
    tr.reset(seed=11)
    b = first_errors(tr)
    assert b != a
    tr.reset(seed=11)
    assert first_errors(tr) == b
    with pytest.raises(ValueError, match="seed"):
        tr.reset(seed=-1)
    saved = tr.state()
    assert saved["seed"] == 11
    other = etsmc.Tracker.from_scenario(sc)
    other.restore(saved)  # a restart continues with the saved seed's draws
    assert other.parts.seed == 11


def test_gymnasium_reset_seed_reaches_the_noise():
    pytest.importorskip("gymnasium")
    from etsmc.interop.gym import TrackingEnv

    env = TrackingEnv(noisy())
    o1, _ = env.reset(seed=1)
    o1b, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    assert np.array_equal(o1, o1b) and not np.array_equal(o1[:3], o2[:3])
    quiet = TrackingEnv(etsmc.load_scenario("exp1_case1"))
    q1, _ = quiet.reset(seed=1)
    q2, _ = quiet.reset(seed=2)
    assert np.array_equal(q1, q2)  # nothing random to draw
