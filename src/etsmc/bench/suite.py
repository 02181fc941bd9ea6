"""The benchmark suite: a versioned TOML file shipped with the package (``etsmc/bench/v1/``),
read into frozen records, and its tasks written out as scenarios.

A **task** is one reference under one condition, run from the tier's seeded set of initial poses
(a ``disc_pose`` Monte Carlo variation around the reference's start, drawn from the suite's seed:
:func:`etsmc.montecarlo.sample`). An **entry** is the controller, observer and trigger sections
that a task's scenario gets. The task scenario of an entry is an ordinary scenario file: its
``[montecarlo]`` section holds the poses (``etsmc montecarlo`` with the suite's seed and the
tier's pose count repeats the benchmark's runs) and its own ``robot.initial_pose`` (and seed) are
those of the first pose, so that ``etsmc run`` repeats the first run.
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from etsmc.config import Scenario, ScenarioError, format_validation_error, parse_scenario


class BenchError(ValueError):
    """A benchmark that cannot run: one line naming the suite, the key or the option."""


class _Record(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class SuiteInfo(_Record):
    name: str
    version: str
    """The suite's version (``v1``): printed in every result file; two versions never mix."""
    seed: Annotated[int, Field(ge=0)]
    """The study seed of every task: the poses and the random stages' draws."""
    description: str = ""


class Poses(_Record):
    radius: Annotated[float, Field(gt=0.0)]
    """Radius of the disc of initial positions around the reference's start, m."""
    heading: tuple[float, float]
    """Range of the initial heading, rad."""


class Tier(_Record):
    duration: Annotated[float, Field(gt=0.0)]
    """Simulated time of a run, s."""
    steady_start: Annotated[float, Field(ge=0.0)]
    """Start of the steady-state window, s (before ``duration``)."""
    poses: Annotated[int, Field(ge=1)]
    """Initial poses per task."""
    references: tuple[str, ...]
    conditions: tuple[str, ...]

    @model_validator(mode="after")
    def _window(self):
        if self.steady_start >= self.duration:
            raise ValueError(f"steady_start = {self.steady_start:g} s must be before duration = "
                             f"{self.duration:g} s")
        return self


class ReferenceTask(_Record):
    tolerance: Annotated[float, Field(gt=0.0)]
    """Success: the run finishes with a steady-state position error below this, m."""
    reference: dict[str, Any]
    """The scenario's ``[reference]`` section."""


class Source(_Record):
    """Where a tuned entry's gains come from (:mod:`etsmc.bench.tuned`)."""

    study: str
    """The shipped tuning study (``etsmc tune STUDY``)."""
    trial: int
    """Its trial whose values the entry has."""
    point: str
    """Which point of the front the trial is (``knee``: :func:`etsmc.bench.tuned.knee`)."""
    front_size: int
    objectives: str
    """The trial's objective values over the study's robustness set, as text."""
    values: dict[str, float]
    """The tuned keys and the trial's values."""
    command: str
    """The command that ran the study."""


class Entry(_Record):
    label: str = ""
    controller: dict[str, Any]
    observer: dict[str, Any] = {}
    trigger: dict[str, Any] = {}
    surface: dict[str, Any] = {}
    """Keys of the sliding surface that differ from the suite's ``[base]`` (a tuned entry's
    ``lam``); empty for the others."""
    source: Source | None = None
    """Where a tuned entry's gains come from; ``None`` for the others."""

    def sections(self) -> dict[str, dict[str, Any]]:
        """The scenario sections of the entry."""
        return {"controller": dict(self.controller), "observer": dict(self.observer),
                "trigger": dict(self.trigger)}

    @property
    def event_triggered(self) -> bool:
        """Whether the entry samples less often than every step (its trigger is not
        ``every_step``): it joins the transmissions-against-accuracy figure."""
        return self.trigger.get("kind", "every_step") != "every_step"


class Suite(_Record):
    suite: SuiteInfo
    base: dict[str, dict[str, Any]]
    poses: Poses
    tiers: dict[str, Tier]
    references: dict[str, ReferenceTask]
    conditions: dict[str, dict[str, dict[str, Any]]]
    entries: dict[str, Entry]
    custom: dict[str, dict[str, Any]]
    """The observer and trigger of a controller entered by kind or ``module:Class``."""

    @model_validator(mode="after")
    def _names(self):
        for tier_name, tier in self.tiers.items():
            for what, names, known in (("references", tier.references, self.references),
                                       ("conditions", tier.conditions, self.conditions)):
                for name in names:
                    if name not in known:
                        raise ValueError(f"tiers.{tier_name}.{what}: {name!r} is not defined "
                                         f"(defined: {', '.join(known)})")
        return self

    @property
    def tag(self) -> str:
        """``name vversion``, as every result file says it."""
        return f"{self.suite.name} {self.suite.version}"

    def tasks(self, tier: str) -> list[Task]:
        """The tasks of ``tier``: every reference under every condition, in the file's order."""
        t = self.tiers[tier]
        return [Task(self, tier, ref, cond) for ref in t.references for cond in t.conditions]


class Task:
    """One reference under one condition in one tier of a suite."""

    def __init__(self, suite: Suite, tier: str, reference: str, condition: str):
        self.suite, self.tier, self.reference, self.condition = suite, tier, reference, condition
        self.name = f"{reference}-{condition}"

    @property
    def tolerance(self) -> float:
        return self.suite.references[self.reference].tolerance

    def data(self, entry_name: str, entry: Entry) -> dict[str, Any]:
        """The plain data of the scenario of ``entry`` on this task (TOML's shape), its
        ``robot.initial_pose`` and seed those of the first pose."""
        s, tier = self.suite, self.suite.tiers[self.tier]
        data: dict[str, Any] = {
            "name": f"bench_{s.suite.version}_{entry_name}_{self.name}".replace("-", "_"),
            "description": f"{s.tag}, tier {self.tier}, task {self.name}, entry {entry_name}"}
        data.update(copy.deepcopy(s.base))
        data.setdefault("simulation", {}).update(duration=tier.duration, seed=0)  # seed: below
        data.setdefault("metrics", {})["steady_start"] = tier.steady_start
        data["reference"] = copy.deepcopy(s.references[self.reference].reference)
        data["robot"] = {"initial_pose": [0.0, 0.0, 0.0]}  # the first pose's, below
        data.update(copy.deepcopy(s.conditions[self.condition]))
        data.update(copy.deepcopy(entry.sections()))
        if entry.surface:  # a tuned entry's surface, over the base's
            data["surface"] = {**data.get("surface", {}), **copy.deepcopy(entry.surface)}
        low, high = s.poses.heading
        data["montecarlo"] = {"max_position_error": self.tolerance, "vary": [
            {"key": "robot.initial_pose", "dist": "disc_pose", "radius": s.poses.radius,
             "low": low, "high": high}]}
        return data

    def scenario(self, entry_name: str, entry: Entry) -> tuple[dict[str, Any], Scenario]:
        """The plain data of the scenario file of ``entry`` on this task (its initial pose and
        seed those of the first run) and the validated scenario the benchmark runs (the same but
        for the initial pose and seed, which each run draws; validated once, since fitting a
        spline reference is the costly part); a :class:`BenchError` naming the task and the entry
        if it is not a valid scenario."""
        from etsmc.montecarlo import sample

        data = self.data(entry_name, entry)
        where = f"{self.suite.tag} task {self.name}, entry {entry_name}"
        try:
            sc = parse_scenario(data, source=where, base_dir=str(SCENARIO_FILES))
        except ScenarioError as exc:
            raise BenchError(str(exc)) from None
        first, _ = sample(sc, data, 0, self.suite.suite.seed)
        return first, sc


SCENARIO_FILES = resources.files("etsmc") / "scenarios"
"""The folder a task's relative file (a recorded path) is found in: the shipped scenarios'."""

VERSIONS_ROOT = resources.files("etsmc") / "bench"
TUNED_FILE = "tuned.toml"
"""The file of a version's tuned variants (:mod:`etsmc.bench.tuned`), beside its ``suite.toml``."""


def versions() -> list[str]:
    """The suite versions shipped (folders ``etsmc/bench/vN/`` with a ``suite.toml``)."""
    return sorted(p.name for p in VERSIONS_ROOT.iterdir()
                  if p.name.startswith("v") and (p / "suite.toml").is_file())


LATEST = "v1"
"""The version ``etsmc bench`` runs unless told otherwise."""


def load_suite(version: str = LATEST, path: str | Path | None = None) -> Suite:
    """The suite ``version`` shipped with etsmc (or the suite file ``path``); a one-line
    :class:`BenchError` for a version that does not exist or a file that is not a suite."""
    if path is None:
        if version not in versions():
            raise BenchError(f"suite version {version!r} does not exist; shipped: "
                             f"{', '.join(versions())}")
        source = f"suite {version}"
        raw = (VERSIONS_ROOT / version / "suite.toml").read_text()
        tuned = VERSIONS_ROOT / version / TUNED_FILE
        extra = tuned.read_text() if tuned.is_file() else ""
    else:
        source, raw, extra = str(path), Path(path).read_text(), ""
    try:
        data = tomllib.loads(raw)
        more = tomllib.loads(extra).get("entries", {})
        clash = sorted(set(more) & set(data.get("entries", {})))
        if clash:
            raise BenchError(f"{source}: {TUNED_FILE} redefines the entries {', '.join(clash)}")
        data.setdefault("entries", {}).update(more)  # the tuned variants after the others
        return Suite.model_validate(data)
    except tomllib.TOMLDecodeError as exc:
        raise BenchError(f"{source}: not valid TOML ({exc})") from None
    except ValidationError as exc:
        raise BenchError(f"{source}: {format_validation_error(exc)}") from None


__all__ = ["LATEST", "TUNED_FILE", "BenchError", "Entry", "Source", "Suite", "Task", "load_suite",
           "versions"]
