"""The draws of a study: the sampler's parameter sets, batch by batch, drawn in a study of its own.

An optuna sampler keeps its state in the study it samples for: the stream of its random
generator and, for NSGA-II, the generations and the parents chosen for each. Drawing in the
stored study would tie the draws to what happens to that storage (which process asked first,
where a kill fell, which trials of a batch were told before a stop). The planner gives the
sampler a study of its own, in memory, that holds only what decides the draws: it asks a batch
there (``population`` draws: an NSGA-II generation, the batch of the other samplers), and tells
it the batch's results, in draw order, once every trial of the batch is complete in the storage.
The draws are then a function of the seed and of the stored results alone:

- every process of a study draws the same parameter sets, so several processes share one
  storage without drawing one set twice (:mod:`etsmc.tuning.storage` lets each set be claimed
  once);
- a stopped or killed study replays its stored results into a fresh planner and draws what the
  uninterrupted study drew: the resumed study is the uninterrupted one, whatever stopped it.

A draw whose parameters make the scenario invalid (a condition between keys) is never scored; it
is told failed with its batch, and the next batch of the same generation draws as many sets
again, so that each generation has ``population`` valid draws, the study's *members*; ``--trials
N`` asks for the first ``N`` members.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass

from etsmc.tuning.scenario import TuneScenario, base_data, trial_scenario
from etsmc.tuning.spec import TuneError, TuneSpec

INVALID_LIMIT = 10
"""Invalid draws in a row, in populations, after which a study is refused (the ranges leave
almost no valid scenario)."""

Result = tuple[list[float], dict[str, float]]
"""A complete trial as the sampler sees it: its objective values and its constraint margins
(``<= 0`` holds), in the order they were computed."""


@dataclass(frozen=True)
class Draw:
    """One parameter set of the study, at its place in the draw order."""

    slot: tuple[int, int]
    """``(batch, index in the batch)``: where the draw is, the same in every process."""
    generation: int
    params: dict[str, float]
    """The tuned keys' values."""
    member: int | None
    """Its order among the study's valid draws (``--trials N`` runs members ``0 .. N - 1``);
    ``None`` for an invalid draw."""
    scenario_json: str | None
    """The trial's validated scenario as JSON (``None`` for an invalid draw)."""
    error: str | None = None
    """Why the parameters make the scenario invalid."""


def make_sampler(spec: TuneSpec):
    """The study's optuna sampler (a new one starts its random stream at the seed)."""
    import optuna

    if spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=spec.population, seed=spec.seed)
    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=spec.seed, multivariate=True,
                                          n_startup_trials=spec.population)
    return optuna.samplers.RandomSampler(seed=spec.seed)


def suggest(trial, spec: TuneSpec) -> dict[str, float]:
    """The sampler's values of the tuned keys for ``trial``."""
    return {p.key: trial.suggest_float(p.key, p.low, p.high, log=p.log) for p in spec.param}


def distributions(spec: TuneSpec) -> dict:
    """optuna's distribution of each tuned key (what a stored trial's parameters are drawn
    from)."""
    from optuna.distributions import FloatDistribution

    return {p.key: FloatDistribution(p.low, p.high, log=p.log) for p in spec.param}


class Planner:
    """The study's draws, made in an in-memory study (module docstring)."""

    def __init__(self, ts: TuneScenario, directions: list[str]):
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.spec = ts.spec
        self._source = ts.source
        self._data = base_data(ts.scenario)
        self._study = optuna.create_study(directions=directions,
                                          sampler=make_sampler(ts.spec))
        self._batches: list[list[tuple[Draw, object]]] = []  # (draw, its in-memory trial)
        self._told = 0  # batches told
        self._members = 0  # valid draws so far
        self._invalid_run = 0  # invalid draws since the last valid one

    @property
    def draws(self) -> list[Draw]:
        """Every draw so far, in draw order."""
        return [d for batch in self._batches for d, _ in batch]

    def wanted(self, n: int) -> list[Draw]:
        """The draws up to the ``n``-th member (members ``0 .. n - 1`` and the invalid draws
        among them), as far as they are drawn."""
        out = []
        for d in self.draws:
            if d.member is not None and d.member >= n:
                break
            out.append(d)
        return out

    def advance(self, n: int, result: Callable[[Draw], Result | None]) -> int:
        """Tell the sampler every drawn batch whose members all have a ``result`` (a complete
        trial in the storage), and draw the next batch while fewer than ``n`` members are drawn;
        return how many batches were drawn."""
        drawn = 0
        while True:
            if self._told == len(self._batches):
                if self._members >= n:
                    return drawn
                self._draw()
                drawn += 1
            batch = self._batches[-1]
            results = [None if d.member is None else result(d) for d, _ in batch]
            if any(d.member is not None and r is None for (d, _), r in zip(batch, results,
                                                                           strict=True)):
                return drawn
            self._tell(batch, results)

    def _draw(self) -> None:
        """Ask the next batch: the rest of the current generation (``population`` members each;
        invalid draws are drawn again), or a whole new one."""
        spec, b = self.spec, len(self._batches)
        generation, done = divmod(self._members, spec.population)
        asked = [self._study.ask() for _ in range(spec.population - done)]
        # every ask first, then every parameter, as the sampler was always asked: NSGA-II draws a
        # child when it is asked, the random fallback as each value is suggested
        batch = []
        for j, trial in enumerate(asked):
            params = suggest(trial, spec)
            try:
                sc = trial_scenario(self._data, spec, params)
            except ValueError as exc:  # pydantic's ValidationError, a condition between keys
                batch.append((Draw((b, j), generation, params, None, None,
                                   _first_line(exc)), trial))
                self._invalid_run += 1
                if self._invalid_run >= INVALID_LIMIT * spec.population:
                    raise TuneError(f"{self._source}: {self._invalid_run} draws in a row of the "
                                    f"[tune] ranges make an invalid scenario ({batch[-1][0].error})"
                                    "; narrow the ranges") from None
                continue
            self._invalid_run = 0
            batch.append((Draw((b, j), generation, params, self._members, sc.model_dump_json()),
                          trial))
            self._members += 1
        self._batches.append(batch)

    def _tell(self, batch, results) -> None:
        from optuna.trial import TrialState

        for (_, trial), res in zip(batch, results, strict=True):
            if res is None:
                self._study.tell(trial, state=TrialState.FAIL)
                continue
            values, margins = res
            for key, margin in margins.items():  # optuna's constraints: <= 0 holds
                trial.set_constraint(key, margin)
            self._study.tell(trial, values)
        self._told += 1


def _first_line(exc: Exception) -> str:
    from pydantic import ValidationError

    from etsmc.config import format_validation_error

    if isinstance(exc, ValidationError):
        return format_validation_error(exc)
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


def params_key(params: dict[str, float]) -> str:
    """A parameter set as a key (two draws with this key score the same)."""
    return json.dumps(sorted(params.items()))


__all__ = ["Draw", "Planner", "Result", "distributions", "make_sampler", "params_key", "suggest"]
