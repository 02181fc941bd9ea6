"""A tuning scenario: a scenario file with a ``[tune]`` section, the tuned keys set into its
data, the checks that refuse a study before any trial runs, and the fingerprint that identifies
the study in its storage.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from etsmc.config import (
    FIXED_SECTIONS,
    Scenario,
    ScenarioError,
    current_keys,
    format_validation_error,
    parse_scenario,
)
from etsmc.params import keys_overlap
from etsmc.tuning.spec import TuneError, TuneSpec, parse_tune


@dataclass(frozen=True)
class TuneScenario:
    """A scenario file with a ``[tune]`` section."""

    scenario: Scenario
    spec: TuneSpec
    text: str
    """The file's text (the exported scenarios keep its comments' source)."""
    source: str


def shipped_tuning() -> list[str]:
    """Names of the shipped scenarios that have a ``[tune]`` section (``etsmc/scenarios``)."""
    folder = resources.files("etsmc") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")
                  and _TUNE_HEADER.search(p.read_text(encoding="utf-8")) is not None)


_TUNE_HEADER = re.compile(r"^\s*\[\[?\s*tune\s*(\.|\])", re.M)
_HEADER = re.compile(r"^\s*\[")


def strip_tune(text: str) -> str:
    """``text`` without its ``[tune]`` tables (``[tune]``, ``[[tune.param]]``, ...): the rest is
    an ordinary scenario. Lines are blanked, not removed, so that line numbers in messages stay
    those of the file."""
    out, inside = [], False
    for line in text.splitlines():
        if _HEADER.match(line):
            inside = bool(_TUNE_HEADER.match(line))
        out.append("" if inside else line)
    return "\n".join(out) + "\n"


def load_tune_scenario(name_or_path: str) -> TuneScenario:
    """Read a tuning scenario: a ``.toml`` path, or the name of a shipped tuning scenario."""
    path = Path(name_or_path)
    if not path.exists() and path.suffix != ".toml" and name_or_path in shipped_tuning():
        res = resources.files("etsmc") / "scenarios" / f"{name_or_path}.toml"
        text, source = res.read_text(encoding="utf-8"), f"<shipped {name_or_path}>"
        base_dir = str(resources.files("etsmc") / "scenarios")
    else:
        if not path.is_file():
            known = ", ".join(shipped_tuning())
            raise TuneError(f"{name_or_path}: no such file and no shipped tuning scenario of "
                            f"that name (shipped: {known})")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise TuneError(f"{path}: cannot read ({exc})") from None
        source, base_dir = str(path), str(path.resolve().parent)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TuneError(f"{source}: malformed TOML: {exc}") from None
    if "tune" not in data:
        raise TuneError(f"{source}: no [tune] section: nothing to tune (see docs/tuning.md)")
    spec = parse_tune(data["tune"], source)
    try:
        sc = parse_scenario(strip_tune(text), source=source, base_dir=base_dir)
    except ScenarioError as exc:
        raise TuneError(str(exc)) from None
    spec = current_spec(spec, sc, source)
    check_spec(sc, spec, source)
    return TuneScenario(sc, spec, text, source)


# --------------------------------------------------------------------------- parameters

def current_spec(spec: TuneSpec, sc: Scenario, source: str | None = None) -> TuneSpec:
    """``spec`` with every tuned key under its current name (an older one warns,
    :func:`etsmc.config.current_keys`): an older key that became several
    (``controller.beta`` -> ``controller.beta1``, ``controller.beta2``) is tuned as the first,
    the others set to the same value (``same``)."""
    params = []
    for p in spec.param:
        keys = [k for old in p.keys for k in current_keys(old, sc, source)]
        params.append(p if keys == list(p.keys) else
                      p.model_copy(update={"key": keys[0], "same": keys[1:]}))
    if all(a is b for a, b in zip(params, spec.param, strict=True)):
        return spec
    return TuneSpec.model_validate({**spec.model_dump(),
                                    "param": [p.model_dump() for p in params]})


def _node(data, keys: list[str]):
    for k in keys:
        if isinstance(data, list):
            if not (k.isdigit() and int(k) < len(data)):
                return None
            data = data[int(k)]
        elif isinstance(data, dict) and k in data:
            data = data[k]
        else:
            return None
    return data


def _set(data, keys: list[str], value: float):
    """A copy of ``data`` with ``value`` at ``keys`` (every entry, when the key holds a list)."""
    if not keys:
        return [value] * len(data) if isinstance(data, list) else value
    key = int(keys[0]) if isinstance(data, list) else keys[0]
    out = list(data) if isinstance(data, list) else dict(data)
    out[key] = _set(data[key], keys[1:], value)
    return out


def base_data(sc: Scenario) -> dict:
    """The scenario's plain data (JSON types)."""
    return json.loads(sc.model_dump_json())


def apply_params(data: dict, spec: TuneSpec, values: dict[str, float]) -> dict:
    """``data`` with each tuned key set to ``values[key]``."""
    for p in spec.param:
        for key in p.keys:
            data = _set(data, key.split("."), float(values[p.key]))
    return data


def trial_scenario(data: dict, spec: TuneSpec, values: dict[str, float]) -> Scenario:
    """The validated scenario of a trial (raises pydantic's ``ValidationError``)."""
    return Scenario.model_validate(apply_params(data, spec, values))


def nominal_values(sc: Scenario, spec: TuneSpec) -> dict[str, float]:
    """The scenario's own value of every tuned key (the first entry of a pair)."""
    data = base_data(sc)
    out = {}
    for p in spec.param:
        v = _node(data, p.key.split("."))
        out[p.key] = float(v[0] if isinstance(v, list) else v)
    return out


def default_values(sc: Scenario, spec: TuneSpec) -> dict[str, float] | None:
    """Today's defaults of every tuned key: the value the schema gives each key when the
    scenario leaves it out (``None`` if a key has no default)."""
    data = base_data(sc)
    out = {}
    for p in spec.param:
        keys = p.key.split(".")
        section = {k: v for k, v in data[keys[0]].items() if k != keys[1]}
        try:
            filled = base_data(Scenario.model_validate({**data, keys[0]: section}))
        except Exception:
            return None
        v = _node(filled, keys)
        v = v[0] if isinstance(v, list) else v
        if v is None:  # e.g. a limit the schema leaves unset (actuator.v_max)
            return None
        out[p.key] = float(v)
    return out


def check_spec(sc: Scenario, spec: TuneSpec, source: str) -> None:
    """Refuse a study that cannot run, before any trial: an unknown or non-numeric key, a range
    leaving the key's allowed range, a check pattern that names no row, a robustness set that
    cannot be drawn."""
    from pydantic import ValidationError

    from etsmc.checks import check
    from etsmc.montecarlo import MonteCarloError, check_variations

    data = base_data(sc)
    every = [(i, p, field, key) for i, p in enumerate(spec.param)
             for field, key in (("key", p.key), *((f"same.{j}", k) for j, k in
                                                  enumerate(p.same)))]
    for i, p, field, key in every:
        at = f"{source}: tune.param.{i}.{field} = {key!r}"
        keys = key.split(".")
        node = _node(data, keys)
        if keys[0] in (*FIXED_SECTIONS, "name", "description") or keys[-1] == "kind":
            raise TuneError(f"{at}: the grid, the reference, the metric definitions (by which "
                            "trials are scored), the study and component kinds cannot be tuned")
        if node is None or len(keys) < 2:
            section = data.get(keys[0])
            allowed = (f"; keys of [{keys[0]}]: {', '.join(sorted(section))}"
                       if isinstance(section, dict) else "")
            raise TuneError(f"{at}: no such key in the scenario{allowed}")
        leaves = node if isinstance(node, list) else [node]
        if not leaves or not all(isinstance(v, float) for v in leaves):
            raise TuneError(f"{at}: not a real-valued key (got {json.dumps(node)})")
        for end, value in (("low", p.low), ("high", p.high)):
            try:
                Scenario.model_validate(_set(data, keys, value))
            except ValidationError as exc:
                raise TuneError(f"{at}: {end} = {value:g} leaves the key's allowed range: "
                                f"{format_validation_error(exc)}") from None
    for i, p in enumerate(spec.param):
        for a, v in ((a, v) for a in p.keys for v in sc.montecarlo.vary):
            b = v.key
            if (v.mode == "set" or v.dist == "disc_pose") and keys_overlap(a, b):
                raise TuneError(f"{source}: tune.param.{i}.key = {a!r}: [montecarlo] sets "
                                f"{b!r} in every run (mode = 'set'), so tuning it changes "
                                "nothing; vary it with mode = 'scale' or 'offset', or tune "
                                "another key")
    report = check(sc)
    keys = [row.key for row in report.rows]
    for i, pat in enumerate(spec.checks):
        if not any(fnmatch.fnmatchcase(k, pat) for k in keys):
            raise TuneError(f"{source}: tune.checks.{i} = {pat!r} names no row of 'etsmc check' "
                            f"for this scenario; rows: {', '.join(keys)}")
    if sc.montecarlo.vary:
        try:
            check_variations(sc, source)
        except MonteCarloError as exc:
            raise TuneError(str(exc)) from None
    elif spec.runs > 1:
        raise TuneError(f"{source}: tune.runs = {spec.runs} but [montecarlo] varies nothing: "
                        "add [[montecarlo.vary]] entries for a robustness set, or set runs = 1")


FINGERPRINT_FORMAT = 2
"""Version of the trials' layout in a study's storage, part of its fingerprint (1: the trials
of etsmc before studies had fingerprints; 2: trials claimed by slot,
:mod:`etsmc.tuning.storage`)."""


def fingerprint(ts: TuneScenario) -> str:
    """The SHA-256 (hex) of what decides a study's trials: the validated scenario (its
    ``description`` aside) and its ``[tune]`` section but ``trials`` and ``export`` (how many
    trials run and how many front points are exported change no trial), with the storage
    layout's version. Comments and the layout of the file do not count; the contents of a file
    the scenario names (a recorded path) do not either, only its name."""
    data = base_data(ts.scenario)
    data.pop("description", None)
    data.pop("tune", None)
    tune = ts.spec.model_dump(mode="json", exclude={"trials", "export"})
    text = json.dumps({"format": FINGERPRINT_FORMAT, "scenario": data, "tune": tune},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


__all__ = ["FINGERPRINT_FORMAT", "TuneScenario", "apply_params", "base_data", "check_spec",
           "default_values", "fingerprint", "load_tune_scenario", "nominal_values",
           "shipped_tuning", "strip_tune", "trial_scenario"]
