"""Randomness belongs to the run.

A run has a seed (``[simulation] seed``, 0 by default). Every random stage draws from its own
stream of it: stage ``name`` (its stream number :data:`STREAMS`) with the stage's own ``seed`` (a
field of the stage's record, 0 by default, to pick another realisation of that stage alone) uses
``numpy.random.default_rng(SeedSequence([run seed, stream, stage seed]))``. Two stages never share
a stream, so a sensor's noise and a channel's losses are independent whatever their seeds.

A Monte Carlo study gives every run a seed of its own, drawn from the study's seed and the run's
index (:func:`run_seed`): each run sees a new realisation of the noise and the losses, and
``runs.csv`` holds the seed (column ``simulation.seed``), so that ``etsmc run`` of the scenario
with that seed repeats the run. ``[montecarlo] common_noise = true`` keeps the scenario's own seed
in every run instead (common random numbers: every run sees the same realisation). A tuning study
scores every trial on the same runs, hence on the same seeds: common random numbers across trials.
"""

from __future__ import annotations

import numpy as np

STREAMS = {"sensor": 0, "channel": 1}
"""Stream number of each random stage; a stage added to the loop takes a number of its own (the
test suite checks that no two share one)."""


def generator(seed: int, stage: str, stage_seed: int = 0) -> np.random.Generator:
    """The generator of stage ``stage`` in a run of seed ``seed`` (module docstring)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), STREAMS[stage],
                                                         int(stage_seed)]))


def run_seed(study_seed: int, run: int) -> int:
    """The seed of run ``run`` of a Monte Carlo study of seed ``study_seed``: 53 bits of
    ``SeedSequence([study_seed, run, 1])`` (the 1 keeps it apart from the inputs' draws,
    ``default_rng([study_seed, run])``): an integer a float64 table holds exactly."""
    state = np.random.SeedSequence([int(study_seed), int(run), 1]).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(11))


__all__ = ["STREAMS", "generator", "run_seed"]
