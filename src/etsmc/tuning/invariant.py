"""Constraints and objectives that no tuned key can change, found before any trial runs.

A study whose constraint holds in every trial constrains nothing; one whose constraint fails in
every trial has no feasible trial; an objective that is the same in every trial ranks nothing.
Three such cases are found here, and refused (exit 2) or warned about:

- ``time_saturated`` when the actuator applies every command as it is (the ideal actuator, or a
  limited one with no limit and no fault, and none of its limits tuned): 0 in every run. As an
  objective it is refused; a limit ``min > 0`` on it is refused (never met), a ``max`` warned
  about (always met).
- ``transmissions`` when the trigger sends on a schedule (every step, periodic) that no tuned
  key changes: the same count in every trial. As an objective it is refused; a limit on it is
  warned about (met by every trial or by none).
- check rows (``[tune] checks``) that no tuned key changes. Each tuned key is set to each end of
  its range, the others at the middle of theirs, and ``etsmc check`` evaluated at each point: a
  row whose verdict and numbers are the same at every point does not depend on the tuned keys
  (to the resolution of these points). Such a row that fails, on the nominal scenario or a run
  of the robustness set, is refused: no trial can meet it. A pattern whose rows all hold that
  way is warned about: it constrains nothing.
"""

from __future__ import annotations

import fnmatch
import json
import math
from collections.abc import Callable

from etsmc.tuning.scenario import TuneScenario, base_data, trial_scenario
from etsmc.tuning.spec import TuneError

LIMITS = ("v_max", "omega_max", "wheel_speed_max", "accel_max", "alpha_max")
"""The fields of an actuator that limit the command (:class:`etsmc.actuators.LimitedActuator`);
an actuator without any, and without faults, applies every command as it is."""


def applies_every_command(ts: TuneScenario) -> bool:
    """The scenario's actuator never applies another command than the controller's, in any
    trial (no limit or fault, none tuned)."""
    act = ts.scenario.actuator
    tuned = {k.split(".")[1] for p in ts.spec.param for k in p.keys if k.startswith("actuator.")}
    return (all(getattr(act, k, None) is None for k in LIMITS) and not getattr(act, "faults", ())
            and not tuned & set(LIMITS))


def _constant(ts: TuneScenario, metric: str, why: str, warn: Callable[[str], None],
              value: float | None = None) -> None:
    """``metric`` is the same in every trial (``value`` where it is known): refuse it as an
    objective, and a limit on it that no trial can meet; warn about any other limit on it."""
    for i, obj in enumerate(ts.spec.objective):
        if obj.metric == metric:
            raise TuneError(f"{ts.source}: tune.objective.{i}: {why}")
    for i, lim in enumerate(ts.spec.limit):
        if lim.metric != metric:
            continue
        if value is None:
            warn(f"{ts.source}: tune.limit.{i} is met by every trial or by none: {why}")
            continue
        if lim.min is not None and lim.min > value:
            raise TuneError(f"{ts.source}: tune.limit.{i}: min = {lim.min:g} is never met: {why}")
        warn(f"{ts.source}: tune.limit.{i} constrains nothing: {why}")


def saturation(ts: TuneScenario, warn: Callable[[str], None]) -> None:
    """Refuse or warn about ``time_saturated`` on an actuator that applies every command."""
    if applies_every_command(ts):
        _constant(ts, "time_saturated", f"time_saturated is 0 in every trial: [actuator] kind = "
                  f"{ts.scenario.actuator.kind!r} applies every command as it is (give it "
                  "limits, kind = 'limited', or use another metric)", warn, value=0.0)


def sends_on_a_schedule(ts: TuneScenario) -> bool:
    """The scenario's trigger sends on a schedule whatever the error (``scheduled``: every step,
    periodic sampling) and no tuned key changes the schedule (a ``trigger.*`` or
    ``simulation.*`` key): the same transmissions in every trial."""
    tuned = {k.split(".")[0] for p in ts.spec.param for k in p.keys}
    return bool(getattr(ts.scenario.trigger, "scheduled", False)) and not tuned & {"trigger",
                                                                                  "simulation"}


def transmissions(ts: TuneScenario, warn: Callable[[str], None]) -> None:
    """Refuse ``transmissions`` as an objective, and warn about a limit on it, when the trigger
    sends on a schedule no tuned key changes (:func:`sends_on_a_schedule`)."""
    if sends_on_a_schedule(ts):
        _constant(ts, "transmissions", f"transmissions is the same in every trial: [trigger] "
                  f"kind = {ts.scenario.trigger.kind!r} sends on a schedule that no tuned key "
                  "changes (tune an event-triggered rule, its period, or use another metric)",
                  warn)


def probes(ts: TuneScenario) -> list[dict[str, float]]:
    """The middle of the tuned ranges (geometric on a log scale), then each key at each end of
    its range with the others at the middle."""
    mid = {p.key: math.sqrt(p.low * p.high) if p.log else 0.5 * (p.low + p.high)
           for p in ts.spec.param}
    out = [mid]
    for p in ts.spec.param:
        out += [{**mid, p.key: p.low}, {**mid, p.key: p.high}]
    return out


def _reading(row) -> str:
    from etsmc.result import dumps_json

    return json.dumps([row.holds, json.loads(dumps_json(row.values, indent=None))])


def check_rows(ts: TuneScenario, warn: Callable[[str], None]) -> None:
    """Refuse a constrained check row that fails in every trial, warn about a pattern whose
    rows hold in every trial (module docstring)."""
    from etsmc.checks import check
    from etsmc.tuning.evaluate import check_reports
    from etsmc.tuning.objectives import draws_margins

    spec = ts.spec
    if not spec.checks:
        return
    data = base_data(ts.scenario)
    points = []
    for values in probes(ts):
        try:
            points.append(trial_scenario(data, spec, values))
        except ValueError:  # a corner that makes the scenario invalid: no trial there
            continue
    readings: dict[str, set[str]] = {}
    for sc in points:
        for row in check(sc).rows:
            if any(fnmatch.fnmatchcase(row.key, pat) for pat in spec.checks):
                readings.setdefault(row.key, set()).add(_reading(row))
    fixed = {key for key, seen in readings.items() if len(seen) == 1}
    if not fixed or not points:
        return
    margins = draws_margins(spec, check_reports(spec, points[0]))  # the nominal and every run
    for key in sorted(fixed):
        margin = margins.get(f"check.{key}")
        if margin is not None and margin > 0.0:
            raise TuneError(f"{ts.source}: tune.checks selects {key!r}, which no tuned key "
                            "changes and which fails (on the nominal scenario or a run of the "
                            "robustness set): no trial can meet it; tune a key it depends on "
                            "or leave the row out")
    for i, pat in enumerate(spec.checks):
        rows = [key for key in readings if fnmatch.fnmatchcase(key, pat)]
        constraining = [key for key in rows if f"check.{key}" in margins]
        if constraining and all(key in fixed for key in constraining):
            warn(f"{ts.source}: tune.checks.{i} = {pat!r} constrains nothing: "
                 f"{', '.join(constraining)} hold(s) whatever the tuned keys")


def check_invariants(ts: TuneScenario, warn: Callable[[str], None]) -> None:
    """The checks of the module docstring, before any trial."""
    saturation(ts, warn)
    transmissions(ts, warn)
    check_rows(ts, warn)


__all__ = ["LIMITS", "applies_every_command", "check_invariants", "check_rows", "probes",
           "saturation", "sends_on_a_schedule", "transmissions"]
