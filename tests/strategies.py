"""Hypothesis strategies for valid scenarios across the whole schema of :class:`Scenario`.

Component parameters (surface, observers, controllers, triggers, metrics) are drawn from their
pydantic field declarations: the type (float, int, Literal, tuple, optional) and the bounds
(``gt``, ``ge``, ``lt``, ``le``) come from the schema, so a new field or a changed range is
followed without editing this module. Every field either keeps its default (the article's value)
or is drawn; unbounded magnitudes are drawn log-uniformly within two decades of the default.
The sections the schema leaves open (durations, signals, poses, names) are drawn from the
ranges the scenario-space test states: runs of 1 s to 600 s, steps of 1e-4 s to 0.1 s and at most
:data:`MAX_STEPS` steps.

:func:`scenarios` draws plain dicts, as a TOML file holds them; :func:`to_toml` writes one.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Annotated, Any, Literal, get_args, get_origin

import annotated_types
from hypothesis import strategies as st

from etsmc.config import ChannelSpec, SimulationSpec
from etsmc.controllers import CONTROLLERS
from etsmc.metrics import MetricsParams
from etsmc.observers import OBSERVERS
from etsmc.surface import SurfaceParams
from etsmc.triggers import TRIGGERS

MAX_STEPS = 50_000
"""Upper bound on ``duration / dt`` so that one drawn run stays well under a second."""
DURATION = (1.0, 600.0)
DT = (1e-4, 0.1)

# Odd but valid names: spaces, TeX dollars, underscores, unicode, path separators, controls.
ODD_NAMES = ["", " ", "a b", "$", "$x$", "50$ and $", "x_1", "_", "^", "\\alpha", "{}", "%s",
             "ünïcødé ñame", "円", "🤖", "a/b", "../up", "/", "C:\\dir", "tab\there", "new\nline",
             '"quoted"', "'single'", "#hash", "[table]", "x = 1", " " * 3, "a" * 200]


# --- schema-derived strategies for component fields --------------------------------------------

@dataclasses.dataclass(frozen=True)
class _Bounds:
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False

    def add(self, item: Any) -> _Bounds:
        if isinstance(item, annotated_types.Gt):
            return dataclasses.replace(self, lo=float(item.gt), lo_open=True)
        if isinstance(item, annotated_types.Ge):
            return dataclasses.replace(self, lo=float(item.ge), lo_open=False)
        if isinstance(item, annotated_types.Lt):
            return dataclasses.replace(self, hi=float(item.lt), hi_open=True)
        if isinstance(item, annotated_types.Le):
            return dataclasses.replace(self, hi=float(item.le), hi_open=False)
        for inner in getattr(item, "metadata", ()):  # a FieldInfo inside Annotated
            self = self.add(inner)
        return self

    def contains(self, x: float) -> bool:
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return above and below


def _log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log(lo), math.log(hi)).map(math.exp).map(lambda x: min(max(x, lo), hi))


def _float_strategy(bounds: _Bounds, default: float | None) -> st.SearchStrategy[float]:
    scale = abs(default) if default else 1.0
    if math.isfinite(bounds.lo) and math.isfinite(bounds.hi):
        drawn = st.floats(bounds.lo, bounds.hi, exclude_min=bounds.lo_open,
                          exclude_max=bounds.hi_open)
        if bounds.lo >= 0.0 and bounds.hi <= 1.0:
            # Open unit intervals (xi, mu_3, gamma, settle_fraction): both ends matter.
            lo = max(bounds.lo, 1e-6)
            hi = bounds.hi - 1e-6 if bounds.hi_open else bounds.hi
            drawn = drawn | _log_uniform(lo, hi)
    elif bounds.lo >= 0.0:
        lo = max(bounds.lo, scale / 100.0)
        drawn = _log_uniform(lo, max(lo * 10.0, scale * 100.0))
        if not bounds.lo_open:
            drawn = drawn | st.just(bounds.lo)
    else:
        drawn = st.floats(-100.0 * scale, 100.0 * scale)
    return drawn.filter(bounds.contains)


def annotation_strategy(annotation: Any, bounds: _Bounds = _Bounds(),
                        default: Any = None) -> st.SearchStrategy[Any]:
    """Values of a field annotation, within its declared bounds (TOML-ready: lists, not tuples)."""
    origin = get_origin(annotation)
    if origin is Annotated:
        base, *meta = get_args(annotation)
        for item in meta:
            bounds = bounds.add(item)
        return annotation_strategy(base, bounds, default)
    if origin is Literal:
        return st.sampled_from(get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        options = [a for a in get_args(annotation) if a is not type(None)]
        inner = st.one_of(*(annotation_strategy(a, bounds, default) for a in options))
        return st.none() | inner if len(options) < len(get_args(annotation)) else inner
    if origin is tuple:
        args = get_args(annotation)
        if len(args) == 2 and args[1] is Ellipsis:  # tuple[X, ...]
            return st.lists(annotation_strategy(args[0], _Bounds()), max_size=3)
        defaults = list(default) if isinstance(default, (tuple, list)) else []
        if len(defaults) != len(args):
            defaults = [None] * len(args)
        return st.tuples(*(annotation_strategy(a, _Bounds(), d)
                           for a, d in zip(args, defaults, strict=True))).map(list)
    if annotation is bool:
        return st.booleans()
    if annotation is int:
        lo = int(bounds.lo) + (1 if bounds.lo_open else 0) if math.isfinite(bounds.lo) else -1000
        hi = int(bounds.hi) - (1 if bounds.hi_open else 0) if math.isfinite(bounds.hi) else 1000
        return st.integers(lo, hi)
    if annotation is float:
        return _float_strategy(bounds, default if isinstance(default, (int, float)) else None)
    if annotation is str:
        return st.text(max_size=20)
    raise NotImplementedError(f"no strategy for field annotation {annotation!r}")


def _fields(cls: type) -> dict[str, Any]:
    fields = getattr(cls, "__pydantic_fields__", None)
    if fields is None:
        fields = cls.model_fields
    return fields


def params_strategy(cls: type, p_default: float = 0.5,
                    skip: tuple[str, ...] = ()) -> st.SearchStrategy[dict[str, Any]]:
    """A table for parameter record ``cls``: each field kept at its default or drawn from its
    declaration (``kind`` always written)."""
    entries: dict[str, st.SearchStrategy[Any]] = {}
    for name, info in _fields(cls).items():
        if name in skip:
            continue
        default = info.default if info.default is not dataclasses.MISSING else None
        if name == "kind":
            entries[name] = st.just(default)
            continue
        bounds = _Bounds()
        for item in info.metadata:
            bounds = bounds.add(item)
        drawn = annotation_strategy(info.annotation, bounds, default)
        entries[name] = drawn if default is None else _maybe(drawn, p_default)
    return st.fixed_dictionaries({}, optional=entries).map(_drop_unset)


_UNSET = object()


def _maybe(drawn: st.SearchStrategy[Any], p_default: float) -> st.SearchStrategy[Any]:
    """The field is left out of the file (its default applies) or drawn."""
    return st.one_of(st.just(_UNSET), drawn) if p_default > 0 else drawn


def _drop_unset(table: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in table.items() if v is not _UNSET and v is not None}


def union_kinds(section: str, skip: tuple[str, ...] = ()) -> dict[str, type]:
    """The kinds of a tagged-union section of :class:`Scenario` and their records."""
    from etsmc.config import Scenario

    kinds = {}
    for member in get_args(Scenario.model_fields[section].annotation):
        if get_origin(member) is Annotated:
            cls, *meta = get_args(member)
            tag = next((m.tag for m in meta if hasattr(m, "tag")), None)
            if tag is not None and tag not in skip:
                kinds[tag] = cls
    return kinds


def drawable_kinds(section: str, skip: tuple[str, ...] = ()) -> dict[str, type]:
    """The kinds of ``section`` whose every field this module can draw from its declaration."""
    kinds = {}
    for tag, cls in union_kinds(section, skip).items():
        try:
            params_strategy(cls)
        except NotImplementedError:
            continue
        kinds[tag] = cls
    return kinds


def component_strategy(registry: dict[str, type]) -> st.SearchStrategy[dict[str, Any]]:
    """Any kind of a component registry, with drawn parameters; ``kind`` always set."""
    return st.sampled_from(sorted(registry)).flatmap(
        lambda kind: params_strategy(registry[kind]).map(lambda t, kind=kind: {**t, "kind": kind}))


# --- sections the schema leaves open -----------------------------------------------------------

def signals(scale: float, zero_weight: bool = True) -> st.SearchStrategy[dict[str, Any]]:
    """A :class:`SignalSpec` table: a constant (special values included) plus 0-2 sinusoids."""
    constants = st.floats(-scale, scale)
    if zero_weight:
        constants = st.sampled_from([0.0, scale, -scale]) | constants
    sinusoid = st.fixed_dictionaries(
        {"amplitude": st.floats(-scale, scale), "frequency": st.sampled_from([0.0])
         | _log_uniform(1e-3, 20.0)},
        optional={"phase": st.floats(-2 * math.pi, 2 * math.pi)})
    return st.fixed_dictionaries({}, optional={"constant": constants,
                                               "sinusoids": st.lists(sinusoid, max_size=2)})


def poses(position: float, heading: float) -> st.SearchStrategy[list[float]]:
    return st.lists(st.floats(-position, position), min_size=2, max_size=2).flatmap(
        lambda xy: st.floats(-heading, heading).map(lambda th: [*xy, th]))


names = st.sampled_from(ODD_NAMES) | st.text(
    st.characters(exclude_categories=["Cs"]), max_size=30)


@st.composite
def simulation(draw: st.DrawFn, max_steps: int = MAX_STEPS) -> dict[str, Any]:
    """``[simulation]``: duration 1-600 s, dt 1e-4-0.1 s, at most ``max_steps`` steps."""
    duration = draw(st.sampled_from([1.0, 10.0, 600.0]) | _log_uniform(*DURATION))
    dt_lo = min(DT[1], max(DT[0], duration / max_steps))
    dt = draw(st.sampled_from([DT[1], dt_lo, 0.01]).filter(lambda x: x >= dt_lo)
              | _log_uniform(dt_lo, DT[1]))
    table: dict[str, Any] = {"duration": duration, "dt": dt}
    fields = _fields(SimulationSpec)
    table |= draw(st.fixed_dictionaries({}, optional={
        "integrator": annotation_strategy(fields["integrator"].annotation),
        "on_violation": annotation_strategy(fields["on_violation"].annotation),
        # up to 1e300: the run goes on until the values themselves overflow
        "max_error": st.sampled_from([1e300]) | _log_uniform(1e-2, 1e6),
        "seed": st.integers(0, 2**63 - 1),
    }))
    return table


@st.composite
def scenarios(draw: st.DrawFn, max_steps: int = MAX_STEPS) -> dict[str, Any]:
    """A valid scenario, as the dict a TOML file holds (at most ``max_steps`` steps, except that
    a 600 s run keeps dt <= 0.1 s)."""
    sim = draw(simulation(max_steps))
    sc: dict[str, Any] = {"simulation": sim}
    n_steps = max(1, int(round(sim["duration"] / sim["dt"])))
    optional = {
        "name": names,
        "description": st.text(max_size=40),
        "robot": st.fixed_dictionaries({}, optional={"initial_pose": poses(50.0, 10.0)}),
        "reference": st.fixed_dictionaries({}, optional={
            "initial_pose": poses(50.0, 10.0), "v": signals(3.0), "omega": signals(2.0)}),
        "disturbance": st.fixed_dictionaries({}, optional={"d1": signals(3.0),
                                                           "d2": signals(3.0)}),
        "surface": params_strategy(SurfaceParams),
        "observer": component_strategy(OBSERVERS),
        "controller": component_strategy(CONTROLLERS),
        "trigger": component_strategy(TRIGGERS),
        "channel": channel(n_steps),
        "metrics": params_strategy(MetricsParams),
        "montecarlo": montecarlo(),
    }
    # Sections that have grown kinds of their own (sensor, actuator, plant): every kind whose
    # fields are plain numbers and choices (a MuJoCo plant needs a model file beside the scenario).
    for section in ("sensor", "actuator", "plant"):
        kinds = drawable_kinds(section, skip=("mujoco",))
        if kinds:
            optional[section] = component_strategy(kinds)
    sc |= draw(st.fixed_dictionaries({}, optional=optional))
    return sc


@st.composite
def channel(draw: st.DrawFn, n_steps: int) -> dict[str, Any]:
    """``[channel]``: loss anywhere in [0, 1] (ends included), delays of 0 to 500 steps (at most
    the run's ``n_steps``, as the schema requires)."""
    fields = _fields(ChannelSpec)
    loss_bounds = _Bounds()
    for item in fields["loss"].metadata:
        loss_bounds = loss_bounds.add(item)
    return draw(st.fixed_dictionaries({}, optional={
        "loss": st.sampled_from([loss_bounds.lo, loss_bounds.hi])
        | st.floats(loss_bounds.lo, loss_bounds.hi),
        "delay_steps": st.sampled_from([0, 1, min(500, n_steps)]) | st.integers(0, min(500, n_steps)),
        "seed": st.integers(0, 2**63 - 1),
    }))


def montecarlo() -> st.SearchStrategy[dict[str, Any]]:
    """``[montecarlo]`` (read by ``etsmc montecarlo``; ``etsmc run`` must accept and ignore it):
    a disc of initial poses and an offset of a disturbance constant, keys every scenario has,
    each at most once."""
    heading = st.floats(-math.pi, math.pi)
    disc = st.tuples(heading, heading, _log_uniform(1e-3, 10.0)).map(
        lambda x: {"key": "robot.initial_pose", "dist": "disc_pose", "low": min(x[:2]),
                   "high": max(x[:2]), "radius": x[2]})
    offset = st.floats(0.0, 1.0).map(
        lambda std: {"key": "disturbance.d1.constant", "dist": "normal", "mode": "offset",
                     "std": std})
    return st.fixed_dictionaries({}, optional={
        "max_position_error": _log_uniform(1e-4, 10.0),
        "vary": st.lists(disc | offset, max_size=2, unique_by=lambda v: v["key"])})


# --- a small TOML writer (tomli_w is not a dependency) -----------------------------------------

def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"non-finite float {v} in a scenario")
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_string(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(data: dict[str, Any]) -> str:
    """TOML text of a scenario dict: top-level scalars, then one ``[table]`` per section (nested
    tables and lists of tables written inline)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for key, table in data.items():
        if isinstance(table, dict):
            lines.append(f"\n[{key}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items() if v is not None]
    return "\n".join(lines) + "\n"
