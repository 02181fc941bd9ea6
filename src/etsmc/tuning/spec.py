"""The ``[tune]`` section of a scenario file: what a tuning study varies, what it optimises,
what a trial must satisfy, and the robustness set every trial is scored on.

This module is self-contained (it imports nothing of :mod:`etsmc.config`), so that the scenario
schema can hold a ``tune: TuneSpec | None`` field without an import cycle. Checks that need the
scenario itself (does a key exist, is a range inside the key's allowed range) are made by
:func:`etsmc.tuning.study.check_spec`, before any trial runs.

```toml
[tune]
runs = 50                 # robustness set: runs of the scenario's [montecarlo] variations
seed = 0                  # of the robustness set and of the sampler
sampler = "nsga2"         # nsga2 (default), tpe or random
population = 20           # trials asked, run and told together (one NSGA-II generation)
checks = ["theorem1.*", "theorem3.*", "discrete.*"]   # rows of `etsmc check` that must hold
min_success = 1.0         # fraction of the robustness set meeting [montecarlo]'s criterion
[[tune.param]]
key = "controller.beta1"  # a pair key (observer.kappa1) sets both entries, kappa1.0 one
same = ["controller.beta2"]  # keys set to the same value in every trial (beta_1 = beta_2)
low = 1.0
high = 20.0
log = true
[[tune.objective]]
metric = "energy"
stat = "mean"             # mean, median, max or q95 over the robustness set
[[tune.limit]]
metric = "position_error"
stat = "max"
max = 1.6e-4
```
"""

from __future__ import annotations

import math
import warnings
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from etsmc.metrics.registry import ALIASES
from etsmc.metrics.registry import METRICS as REGISTRY
from etsmc.params import keys_overlap

METRICS: dict[str, str] = {m.key: f"{m.definition}" + (f", {m.unit}" if m.unit else "")
                           for m in REGISTRY}
"""The metrics a tuning study can optimise or limit (every metric of
:data:`etsmc.metrics.METRICS`), with their definitions; a settling time that is undefined (the
error never settles) counts as the horizon."""

STATS = ("mean", "median", "max", "q95")
"""How a metric over the robustness set becomes one number."""

Metric = Literal[tuple(METRICS) + tuple(ALIASES)]
Stat = Literal["mean", "median", "max", "q95"]
Finite = Annotated[float, Field(allow_inf_nan=False)]


class TuneError(ValueError):
    """A tuning request that cannot be carried out (one-line message)."""


def _canonical(record):
    """``record`` with its metric's current name (an older name of :data:`ALIASES` warns)."""
    if record.metric in ALIASES:
        new = ALIASES[record.metric]
        warnings.warn(f"[tune] metric = {record.metric!r} is the older name of {new!r}; it goes "
                      "in the next release", FutureWarning, stacklevel=2)  # shown to end users
        object.__setattr__(record, "metric", new)  # frozen: set once, at validation
    return record


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Param(_Model):
    """One tuned parameter: a real-valued key of the scenario and its range."""

    key: str
    """Dotted key (``controller.k``, ``observer.kappa1.0``); a key holding a pair
    (``observer.kappa1``) sets both entries to the same value. The trial's column is named by
    it."""
    same: list[str] = Field(default_factory=list)
    """Further keys set to the same value in every trial (``key = "controller.beta1"``,
    ``same = ["controller.beta2"]``: ``beta_1 = beta_2``)."""
    low: Finite
    high: Finite
    log: bool = False
    """Sample on a log scale (``0 < low``)."""

    @model_validator(mode="after")
    def _range(self):
        if not self.low < self.high:
            raise ValueError(f"empty range: low = {self.low:g} must be below high = "
                             f"{self.high:g}")
        if self.log and not self.low > 0.0:
            raise ValueError(f"log = true needs 0 < low, got low = {self.low:g}")
        return self

    @property
    def keys(self) -> tuple[str, ...]:
        """Every key the parameter sets: ``key``, then ``same``."""
        return (self.key, *self.same)


class Objective(_Model):
    """One objective: a metric's statistic over the robustness set."""

    metric: Metric
    stat: Stat = "mean"
    direction: Literal["minimize", "maximize"] = "minimize"

    _canonical = model_validator(mode="after")(lambda self: _canonical(self))

    @property
    def name(self) -> str:
        return f"{self.stat}_{self.metric}"


class Limit(_Model):
    """A constraint on a metric's statistic: ``min <= value <= max``."""

    metric: Metric
    stat: Stat = "max"
    max: Finite | None = None
    min: Finite | None = None

    _canonical = model_validator(mode="after")(lambda self: _canonical(self))

    @model_validator(mode="after")
    def _bound(self):
        if self.max is None and self.min is None:
            raise ValueError("a limit needs max or min")
        if self.max is not None and self.min is not None and not self.min <= self.max:
            raise ValueError(f"min = {self.min:g} exceeds max = {self.max:g}")
        return self

    @property
    def name(self) -> str:
        return f"{self.stat}_{self.metric}"


class TuneSpec(_Model):
    """A scenario's ``[tune]`` section: the keys a study varies (``param``), what it optimises
    (``objective``), what every trial must satisfy (``limit``, ``checks``, ``min_success``) and
    the robustness set each trial is scored on (docs/tuning.md)."""

    param: list[Param] = Field(min_length=1)
    objective: list[Objective] = Field(min_length=1)
    limit: list[Limit] = Field(default_factory=list)
    checks: list[str] = Field(default_factory=list)
    """``fnmatch`` patterns of :func:`etsmc.check` row keys that must hold (``theorem4.*``,
    ``discrete.*``). A row whose ``holds`` is ``None`` (a bound, a premise) never constrains."""
    min_success: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    """Fraction of the robustness set that must meet ``[montecarlo] max_position_error``."""
    min_finished: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0
    """Fraction of the robustness set that must finish (no divergence, no singular command)."""
    runs: Annotated[int, Field(ge=1, le=100_000)] = 50
    """Runs of the scenario's ``[montecarlo]`` variations each trial is scored on (the same
    draws for every trial: common random numbers); one nominal run without variations."""
    seed: Annotated[int, Field(ge=0)] = 0
    sampler: Literal["nsga2", "tpe", "random"] = "nsga2"
    population: Annotated[int, Field(ge=2, le=10_000)] = 20
    """Trials asked, scored and told together: an NSGA-II generation, the batch of the other
    samplers. Batches make a study's trials independent of the number of workers."""
    trials: Annotated[int, Field(ge=1)] = 200
    """Trials of the study when ``--trials`` is not given."""
    export: Annotated[int, Field(ge=1, le=1000)] = 12
    """Scenario files written for at most this many points of the front, spread along it."""

    @model_validator(mode="after")
    def _unique(self):
        keys = [k for p in self.param for k in p.keys]
        for i, a in enumerate(keys):
            for b in keys[i + 1:]:
                if keys_overlap(a, b):
                    raise ValueError(f"param keys {a!r} and {b!r} overlap: each key is tuned "
                                     "once")
        names = [o.name for o in self.objective]
        if len(set(names)) != len(names):
            raise ValueError(f"an objective is listed twice ({', '.join(names)})")
        return self


def parse_tune(data: object, source: str) -> TuneSpec:
    """Validate a ``[tune]`` table; a problem raises :class:`TuneError` with one line naming
    ``source``, the key and the allowed values."""
    if not isinstance(data, dict):
        raise TuneError(f"{source}: [tune] must be a table")
    try:
        return TuneSpec.model_validate(data)
    except ValidationError as exc:
        raise TuneError(f"{source}: {format_errors(exc)}") from None


def format_errors(exc: ValidationError) -> str:
    """One clause per problem: ``tune.objective.0.metric must be one of ..., got 'x'``."""
    parts = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in ("tune", *err["loc"]))
        kind, got = err["type"], err.get("input")
        msg = err["msg"].removeprefix("Value error, ")
        if kind == "literal_error":
            text = f"must be one of {err['ctx']['expected']}, got {got!r}"
        elif kind == "extra_forbidden":
            section = ".".join(str(p) for p in ("tune", *err["loc"][:-1]))
            text = f"is not a key of [{section}]"
        elif kind == "missing":
            text = "is required"
        elif kind == "too_short":
            text = "needs at least one entry"
        elif kind in ("greater_than_equal", "less_than_equal", "greater_than", "less_than"):
            text = f"{msg}, got {got!r}"
        elif kind == "value_error":
            text = msg
        else:
            text = f"{msg}, got {got!r}"
        parts.append(f"{loc} {text}" if kind != "value_error" else f"{loc}: {text}")
    return "; ".join(parts)


def statistic(values, stat: str) -> float:
    """``stat`` of a sequence of numbers (``inf`` for none)."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return math.inf
    if stat == "mean":
        return float(np.mean(v))
    if stat == "median":
        return float(np.median(v))
    if stat == "max":
        return float(np.max(v))
    return float(np.quantile(v, 0.95))


__all__ = ["METRICS", "STATS", "Limit", "Objective", "Param", "TuneError", "TuneSpec",
           "format_errors", "parse_tune", "statistic"]
