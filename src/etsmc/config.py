"""Scenario files: a validated TOML description of one simulation.

A scenario covers every parameter of plant, reference, disturbance, surface, observer,
controller, trigger, integrator and metrics; every key is checked (unknown keys, types, ranges)
and any problem is reported as a :class:`ScenarioError` whose message names the file, the key and
the allowed values, in one line: ``exp.toml: surface.xi must satisfy 0 < xi < 1, got 1.2``. The
article's scenarios ship inside the package (``etsmc/scenarios/*.toml``) and are loaded by name.

Validation is strict and the same on every path (:func:`load_scenario`, :func:`parse_scenario`,
:meth:`Scenario.replace`, ``Scenario(...)``, ``Scenario.model_validate``,
``Scenario.model_construct``, ``Scenario.model_copy(update=...)``): the data is validated in
pydantic's JSON mode, where a TOML array is a valid tuple, a quoted number or a boolean is not a
number, an integer is a valid float but a float is not a valid integer, and NaN or infinity is
never accepted (:data:`etsmc.params.STRICT`). Allowed ranges are read from the fields' own
constraints, so that no range is written twice.

Limits (beyond which a scenario is refused before anything runs):

- :data:`MAX_STEPS` steps ``round(duration / dt)``; the message states the memory a run would
  need (:data:`BYTES_PER_STEP`);
- ``channel.delay_steps`` at most the number of steps;
- scenario files of at most :data:`MAX_FILE_BYTES` bytes, UTF-8 text;
- every Monte Carlo variation (:class:`Variation`) must keep its key within the key's allowed
  range over the whole support of its distribution.
"""

from __future__ import annotations

import codecs
import dataclasses
import functools
import json
import math
import tomllib
import types
import warnings
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from statistics import NormalDist
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import annotated_types
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    TypeAdapter,
    ValidationError,
    model_validator,
)
from pydantic.fields import FieldInfo

from etsmc import components
from etsmc.metrics import MetricsParams
from etsmc.params import Positive, keys_overlap
from etsmc.references import DEFAULT_REFERENCE_KIND, SignalSpec
from etsmc.signals import Signal
from etsmc.surface import SurfaceParams
from etsmc.tuning.spec import TuneSpec

MAX_STEPS = 10_000_000
"""Largest number of steps ``round(duration / dt)`` of one run."""
BYTES_PER_STEP = 270
"""Memory of one run per step, bytes: the peak of :func:`etsmc.simulate` measured with
``tracemalloc`` (268 bytes per step for 1e5 and 1e6 steps, RK4): the logged result (about 20
floats of 8 bytes per step) plus the reference and disturbance tables and the work arrays."""
MAX_FILE_BYTES = 1_000_000
"""Largest scenario file, bytes (the shipped ones are about 2 kB)."""


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message is one line naming file, key and problem."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class SimulationSpec(_Model):
    dt: Positive = 0.01
    """Fixed step, s (Experiment 1: 0.01 s); at most ``duration``."""
    duration: Positive = 60.0
    """Horizon, s (Experiment 1: 60 s); at most :data:`MAX_STEPS` steps of ``dt``."""
    integrator: Literal["euler", "rk4"] = "rk4"
    """Plant integrator (the article does not name one)."""
    max_error: Positive = 100.0
    """Divergence bound on ``|E_x|`` and ``|E_y|``, m: the run stops beyond it."""
    on_violation: Literal["warn", "error"] = "warn"
    """What a violated condition of the theory checks (:mod:`etsmc.checks`) does before a run:
    ``"warn"`` prints one line per condition and runs; ``"error"`` refuses to run (exit 2)."""
    seed: int = Field(0, ge=0, le=2**63 - 1)
    """The run's seed: every random stage (sensor noise, packet loss) draws from its own stream
    of it (:mod:`etsmc.randomness`). A Monte Carlo study gives each run a seed of its own (the
    ``simulation.seed`` column of ``runs.csv``) unless ``[montecarlo] common_noise = true``."""

    @property
    def n_steps(self) -> int:
        """Number of steps ``round(duration / dt)`` (at least 1)."""
        return max(1, int(round(self.duration / self.dt)))

    @model_validator(mode="after")
    def _grid(self):
        if self.dt > self.duration:
            raise ValueError(f"simulation.dt must satisfy 0 < dt <= duration = "
                             f"{_num(self.duration)}, got {_num(self.dt)}")
        steps = self.duration / self.dt
        if steps > MAX_STEPS + 0.5:
            need = (f"about {_bytes(steps * BYTES_PER_STEP)} of memory" if math.isfinite(steps)
                    else "unbounded memory")
            raise ValueError(
                f"simulation: duration / dt = {_num(self.duration)} / {_num(self.dt)} = "
                f"{steps:.3g} steps exceeds the limit of {MAX_STEPS:,} steps (a run would need "
                f"{need}, {BYTES_PER_STEP} bytes per step); increase dt or shorten duration")
        return self


class RobotSpec(_Model):
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """``q(0) = [x, y, theta]`` (m, m, rad)."""
    initial_velocity: tuple[float, float] = (0.0, 0.0)
    """Body velocity ``(v, omega)`` at ``t = 0`` (m/s, rad/s) of a plant with dynamics
    (``dynamic``, ``mujoco``); the kinematic plant has no velocity of its own."""


class DisturbanceSpec(_Model):
    d1: SignalSpec = SignalSpec()
    """Disturbance on the linear velocity channel, m/s."""
    d2: SignalSpec = SignalSpec()
    """Disturbance on the angular velocity channel, rad/s."""

    def signal(self) -> Signal:
        return Signal.from_channels([self.d1.channel(), self.d2.channel()])


def _kinds(default: str, *classes) -> Any:
    """A union of component records told apart by ``kind``; a table without ``kind`` gets
    ``default`` (the article's component). A callable discriminator rather than a "before"
    validator: those hand the validator below them Python objects, which breaks the JSON-mode
    strictness that reads a TOML array as a tuple."""

    def kind(value):
        if isinstance(value, dict):
            return value.get("kind", default)
        return getattr(value, "kind", None)

    kind.__name__ = "kind"
    members = tuple(Annotated[cls, Tag(cls.kind)] for cls in classes)
    return Annotated[Union[members], Discriminator(kind)]  # noqa: UP007 (a runtime tuple)


DEFAULT_KINDS = {**components.DEFAULTS, "reference": DEFAULT_REFERENCE_KIND}
"""The kind of each component section without ``kind``: the article's component."""


def _registered(role: str) -> tuple[type, ...]:
    """The record classes of a role's registered kinds (:mod:`etsmc.components`)."""
    return tuple(components.kinds(role).values())


_UNIONS = {role: _kinds(DEFAULT_KINDS[role], *_registered(role)) for role in components.ROLES}
"""Each component section's type: a union of the role's registered kinds, told apart by
``kind`` (so a plug-in's kind is a valid scenario section)."""
ObserverSpec, ControllerSpec, TriggerSpec = (_UNIONS[r] for r in ("observer", "controller",
                                                                   "trigger"))
ReferenceSpec, SensorSpec, ActuatorSpec, PlantSpec = (_UNIONS[r] for r in (
    "reference", "sensor", "actuator", "plant"))


def _default(role: str):
    """The default record of a component section (the article's component)."""
    return {cls.kind: cls for cls in _registered(role)}[DEFAULT_KINDS[role]]()


class ChannelSpec(_Model):
    """The sensor-to-controller link (beyond the article): packet loss and a fixed delay."""

    loss: float = Field(0.0, ge=0.0, le=1.0)
    """Probability that a sent sample is lost (independent per transmission)."""
    delay_steps: int = Field(0, ge=0)
    """Steps between an event and the moment its command takes effect; at most the number of
    steps of the run."""
    seed: int = Field(0, ge=0)
    """The channel's own seed: with the run's ``simulation.seed`` it picks which packets are
    lost (:mod:`etsmc.randomness`)."""

    @property
    def random(self) -> bool:
        """Whether the channel draws random numbers (a loss probability above 0)."""
        return self.loss > 0.0


class Variation(_Model):
    """One varied input of a Monte Carlo study.

    ``key`` is a dotted path into the scenario (``"disturbance.d1.sinusoids.0.amplitude"``,
    ``"controller.k"``, ``"robot.initial_pose.2"``): a real-valued key outside ``reference``,
    ``simulation``, ``metrics`` (every run is scored by the same definitions), ``montecarlo``
    and ``tune``. ``dist`` draws a number: ``uniform`` on ``[low, high]``
    (default ``[0, 1]``), ``loguniform`` on ``[low, high]``, ``normal(mean, std)``, truncated to
    ``[low, high]`` when either is given (either may be left out). ``mode`` applies the draw:
    ``set`` (the value), ``scale`` (nominal times the draw) or ``offset`` (nominal plus the
    draw). ``dist = "disc_pose"`` (``key = "robot.initial_pose"``) places the robot uniformly in a
    disc of ``radius`` around the reference's initial position with a heading uniform on
    ``[low, high]`` (rad, absolute: not relative to the reference's heading); the nominal
    ``robot.initial_pose`` is not used.

    Every value the variation can give, over the whole support of its distribution, must lie in
    the key's allowed range: a ``normal`` variation of a bounded key (``surface.xi``, a positive
    gain) must be truncated.
    """

    key: str
    dist: Literal["uniform", "normal", "loguniform", "disc_pose"] = "uniform"
    mode: Literal["set", "scale", "offset"] = "set"
    low: float | None = None
    high: float | None = None
    mean: float = 0.0
    std: float = Field(1.0, ge=0.0)
    radius: float = Field(1.0, gt=0.0)

    @model_validator(mode="after")
    def _check(self):
        if self.dist != "normal":
            # Fill the documented defaults (the record is frozen, hence object.__setattr__).
            object.__setattr__(self, "low", 0.0 if self.low is None else self.low)
            object.__setattr__(self, "high", 1.0 if self.high is None else self.high)
        lo, hi = self.draw_support()
        if not lo <= hi:
            raise ValueError(f"low = {_num(self.low)} must not exceed high = {_num(self.high)}")
        if self.dist == "loguniform" and not self.low > 0.0:
            raise ValueError(f"loguniform needs 0 < low <= high, got low = {_num(self.low)}")
        if self.dist == "normal" and (self.low is not None or self.high is not None):
            mass = self.truncated_mass()
            if not mass > 1e-9:
                raise ValueError(f"normal(mean {_num(self.mean)}, std {_num(self.std)}) truncated "
                                 f"to [{_num(lo)}, {_num(hi)}] holds almost none of its mass "
                                 f"({mass:.2g})")
        if self.dist == "disc_pose" and self.key != "robot.initial_pose":
            raise ValueError("disc_pose applies to key = 'robot.initial_pose' only")
        return self

    def draw_support(self) -> tuple[float, float]:
        """Smallest and largest draw (before ``mode``); infinite for an untruncated normal."""
        if self.dist == "normal":
            if self.std == 0.0:
                return self.mean, self.mean
            return (-math.inf if self.low is None else self.low,
                    math.inf if self.high is None else self.high)
        return self.low, self.high

    def truncated_mass(self) -> float:
        """Probability of the truncation interval under ``normal(mean, std)``."""
        lo, hi = self.draw_support()
        if self.std == 0.0:
            return 1.0 if lo <= self.mean <= hi else 0.0
        nd = NormalDist(self.mean, self.std)
        return (1.0 if hi == math.inf else nd.cdf(hi)) - (0.0 if lo == -math.inf else nd.cdf(lo))

    def truncated_normal(self, u: float) -> float:
        """The truncated normal's quantile at ``u`` in ``[0, 1)`` (inverse-CDF sampling)."""
        lo, hi = self.draw_support()
        if self.std == 0.0:
            return self.mean
        nd = NormalDist(self.mean, self.std)
        a = 0.0 if lo == -math.inf else nd.cdf(lo)
        b = 1.0 if hi == math.inf else nd.cdf(hi)
        p = min(max(a + u * (b - a), 1e-300), 1.0 - 1e-16)
        return min(max(nd.inv_cdf(p), lo), hi)

    def support(self, nominal: float) -> tuple[float, float]:
        """Smallest and largest value this variation can give to a key of value ``nominal``."""
        lo, hi = self.draw_support()
        if self.mode == "scale":
            ends = [nominal * x if nominal != 0.0 else 0.0 for x in (lo, hi)]
            return min(ends), max(ends)
        if self.mode == "offset":
            return nominal + lo, nominal + hi
        return lo, hi


class MonteCarloSpec(_Model):
    """What a Monte Carlo study varies, and what counts as a success."""

    vary: list[Variation] = Field(default_factory=list)
    common_noise: bool = False
    """``false`` (default): every run gets a seed of its own, drawn from the study's seed and the
    run's index, so each run sees a new realisation of the sensor noise and the packet losses;
    ``true``: every run keeps ``simulation.seed`` (common random numbers). Only for a scenario
    with a random stage (a noisy sensor, a lossy channel)."""
    max_position_error: Positive = 0.01
    """Success: the run finished (status ok) and ``max sqrt(E_x^2 + E_y^2)`` over
    ``t >= metrics.steady_start`` is below this, m."""

    @model_validator(mode="after")
    def _each_key_once(self):
        keys = [v.key for v in self.vary]
        for j, b in enumerate(keys):
            for i, a in enumerate(keys[:j]):
                if keys_overlap(a, b):
                    raise ValueError(f"montecarlo.vary.{j}.key = {b!r} overlaps "
                                     f"montecarlo.vary.{i}.key = {a!r}: a key may vary once (the "
                                     "later draw would overwrite the earlier one)")
        return self


RANDOM_KEYS = ("sensor.noise_std", "channel.loss")
"""Keys whose value makes a stage random (:mod:`etsmc.randomness`)."""

FIXED_SECTIONS = ("reference", "simulation", "metrics", "montecarlo", "tune")
"""Sections a Monte Carlo study cannot vary (the shared reference, the grid, the metric
definitions every run is scored by, the study)."""


class Scenario(_Model):
    """One simulation, as read from a scenario file.

    Build one from plain data (tables as dicts, arrays as lists) with :func:`parse_scenario`,
    :meth:`replace` or ``Scenario.model_validate``; ``Scenario(...)`` takes validated section
    records (``Scenario(surface=SurfaceParams(xi=0.3))``).
    """

    name: str = "scenario"
    description: str = ""
    simulation: SimulationSpec = SimulationSpec()
    robot: RobotSpec = RobotSpec()
    reference: ReferenceSpec = _default("reference")
    disturbance: DisturbanceSpec = DisturbanceSpec()
    surface: SurfaceParams = SurfaceParams()
    observer: ObserverSpec = _default("observer")
    controller: ControllerSpec = _default("controller")
    trigger: TriggerSpec = _default("trigger")
    channel: ChannelSpec = ChannelSpec()
    sensor: SensorSpec = _default("sensor")
    """What the robot measures (beyond the article: noise, quantisation, rate)."""
    actuator: ActuatorSpec = _default("actuator")
    """What the robot applies (beyond the article: limits, faults)."""
    plant: PlantSpec = _default("plant")
    """What the robot is: the article's kinematics (2.1), a dynamic model or MuJoCo physics."""
    metrics: MetricsParams = MetricsParams()
    montecarlo: MonteCarloSpec = MonteCarloSpec()
    tune: TuneSpec | None = None
    """A tuning study (``etsmc tune``, :mod:`etsmc.tuning`); ignored by run, check and
    montecarlo."""

    @classmethod
    def model_validate(cls, obj: Any, **kwargs: Any) -> Scenario:
        """Validate ``obj`` (plain data, as a TOML file gives it, or a scenario) strictly, as
        files are; raises pydantic's ``ValidationError``, or :class:`ScenarioError` for data
        that no TOML file holds (a key that is not a string, a table that holds itself)."""
        if isinstance(obj, Mapping):
            obj = _current_names(obj)
        return cls.model_validate_json(_json_text(obj), context=kwargs.get("context"))

    @classmethod
    def model_construct(cls, _fields_set: set[str] | None = None, **values: Any) -> Scenario:
        """Validated like every other way of building a scenario: no unvalidated scenario can
        reach the engine."""
        return cls.model_validate(values)

    def model_copy(self, *, update: dict[str, Any] | None = None, deep: bool = False) -> Scenario:
        """A copy; with ``update``, re-validated as :meth:`replace` does."""
        return self.replace(**update) if update else super().model_copy(deep=deep)

    @model_validator(mode="after")
    def _cross_checks(self):
        steps = self.simulation.n_steps
        if self.channel.delay_steps > steps:
            raise ValueError(f"channel.delay_steps must satisfy 0 <= delay_steps <= {steps:,} "
                             f"(the number of steps, duration / dt), got "
                             f"{self.channel.delay_steps:,}")
        for i, v in enumerate(self.montecarlo.vary):
            _check_variation(self, i, v)
        varied = any(v.key.startswith(RANDOM_KEYS) for v in self.montecarlo.vary)
        if self.montecarlo.common_noise and not (self.random or varied):
            raise ValueError("montecarlo.common_noise = true, but the scenario has no random "
                             "stage to share (sensor.noise_std is zero or the sensor is ideal, "
                             "and channel.loss = 0): remove common_noise or add noise or loss")
        self.reference.check_horizon(self.simulation.duration)
        act = self.actuator
        if getattr(act, "v_max", None) is not None or getattr(act, "omega_max", None) is not None:
            self.reference.check_limits(self.simulation.duration, act.v_max, act.omega_max)
        for i, f in enumerate(getattr(self.actuator, "faults", ())):
            if f.start >= self.simulation.duration:
                raise ValueError(f"actuator.faults.{i}.start must satisfy start < duration = "
                                 f"{_num(self.simulation.duration)} (a fault from then on never "
                                 f"acts), got {_num(f.start)}")
        for key in ("wheel_radius", "track_width"):  # one robot: one geometry
            a, b = getattr(self.actuator, key, None), getattr(self.plant, key, None)
            if a is not None and b is not None and not math.isclose(a, b, rel_tol=1e-12):
                raise ValueError(f"actuator.{key} = {_num(a)} m and plant.{key} = {_num(b)} m "
                                 "describe one robot and must agree")
        free = [f for f in getattr(self.actuator, "faults", ()) if f.kind == "free"]
        if free and not getattr(self.plant, "torques", False):
            able = [k for k, c in components.kinds("plant").items() if getattr(c, "torques", False)]
            raise ValueError(f"actuator.faults: a 'free' (free-spinning) wheel transmits no "
                             f"torque, which plant kind {self.plant.kind!r} cannot express; use "
                             f"[plant] kind = {' or '.join(repr(k) for k in able)}")
        return self

    @property
    def random(self) -> bool:
        """Whether a stage of the run draws random numbers (:mod:`etsmc.randomness`)."""
        return bool(getattr(self.sensor, "random", False) or self.channel.random)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level sections (or ``"section.key"`` paths) replaced, re-validated.

        One number for a key holding a pair sets both entries (``"observer.kappa1": 3.0``), as
        a tuned key does; an older key name (:func:`current_keys`) warns and sets the current
        one(s).
        Raises :class:`ScenarioError` (one line naming the key) for an unknown key, a path
        through a value that is not a table or an array, or a value out of range.
        """
        data = self.model_dump(mode="json")
        where = f"{self.name}.replace"
        for older, change in changes.items():
            paths = current_keys(older, data, where)
            split = len(paths) > 1 and isinstance(change, (list, tuple)) and \
                len(change) == len(paths)  # an older pair key that became scalars
            for j, path in enumerate(paths):
                value = change[j] if split else change
                keys = path.split(".")
                node = data
                for depth, key in enumerate(keys[:-1]):
                    node = _child(node, key, ".".join(keys[:depth + 1]), path, where)
                if isinstance(node, list):
                    node[_index(node, keys[-1], ".".join(keys[:-1]), where)] = value
                elif isinstance(node, dict):
                    # one number for a key holding a pair sets both entries, as a tuned key does
                    old = node.get(keys[-1])
                    pair = isinstance(old, list) and len(keys) > 1 and _number(value) and \
                        all(_number(x) for x in old)
                    node[keys[-1]] = [value] * len(node[keys[-1]]) if pair else value
                else:
                    raise ScenarioError(f"{where}: {path}: {'.'.join(keys[:-1])} is "
                                        f"{_show(node)}, not a table or an array")
        return _validated(data, where)

    def with_sections(self, **texts: str) -> Scenario:
        """A copy with whole top-level sections replaced by JSON ``texts``
        (``with_sections(robot='{"initial_pose": [1, 0, 0]}')``), each validated strictly as a
        file's section is, then the whole scenario's cross-checks run again; the other sections
        are this scenario's very objects.

        What :meth:`replace` does for a few sections at a fraction of its cost (no encoding and
        re-validating the rest): a Monte Carlo batch builds every run's scenario this way, and
        :func:`etsmc.simulate.build_loop` (``like=``) repacks only the sections that differ.
        Raises :class:`ScenarioError` (one line naming the key).
        """
        try:
            update = {name: _section_adapter(name).validate_json(text, strict=True)
                      for name, text in texts.items()}
            new = BaseModel.model_copy(self, update=update)  # each section validated above
            new._cross_checks()  # and the whole scenario here
            return new
        except ValueError:  # ValidationError too: the whole scenario's message, keys and all
            data = self.model_dump(mode="json")
            data.update({name: json.loads(text) for name, text in texts.items()})
            _validated(data, f"{self.name}.with_sections")
            raise


def _rebuild() -> None:
    """Follow the registry: each component section's union anew, the scenario model rebuilt and
    the caches that read its schema cleared (a kind registered after etsmc was imported, as a
    script that defines its own controller does)."""
    from etsmc import dispatch
    from etsmc.components import generate

    for role in components.ROLES:
        _UNIONS[role] = _kinds(DEFAULT_KINDS[role], *_registered(role))
        default = Scenario.model_fields[role].default
        Scenario.model_fields[role] = FieldInfo.from_annotated_attribute(_UNIONS[role], default)
        Scenario.__annotations__[role] = _UNIONS[role]
    Scenario.model_rebuild(force=True)
    for cached in (_section_adapter, _fields_of, _field_at):
        cached.cache_clear()
    dispatch.reset()
    generate.reset()


components.on_change(_rebuild)


@functools.cache
def _section_adapter(name: str) -> TypeAdapter:
    """The validator of the top-level section ``name`` of :class:`Scenario`, as the scenario's
    own (a :class:`ScenarioError` for a name that is not a section)."""
    f = Scenario.model_fields.get(name)
    if f is None:
        raise ScenarioError(f"{name!r} is not a section of a scenario")
    return TypeAdapter(Annotated[f.annotation, *f.metadata] if f.metadata else f.annotation)


def _child(node, key: str, at: str, path: str, where: str):
    """The item ``key`` of ``node`` on the way to ``path`` (created empty if missing, so that
    validation reports the unknown key)."""
    if isinstance(node, dict):
        return node.setdefault(key, {})
    if isinstance(node, list):
        return node[_index(node, key, at.rsplit(".", 1)[0], where)]
    raise ScenarioError(f"{where}: {path}: {at.rsplit('.', 1)[0]} is {_show(node)}, not a table "
                        "or an array")


def _index(node: list, key: str, at: str, where: str) -> int:
    if key.isdigit() and int(key) < len(node):
        return int(key)
    raise ScenarioError(f"{where}: {at}.{key}: {at} is an array of {len(node)} item(s), "
                        f"indices 0 to {len(node) - 1}")


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _validated(data: Any, source: str, base_dir: str | None = None) -> Scenario:
    if isinstance(data, Mapping):  # an older key's warning names the file; translated once here
        data = _current_names(data, source)
    try:
        return Scenario.model_validate_json(_json_text(data), context={"base_dir": base_dir}
                                            if base_dir else None)
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {format_validation_error(exc)}") from None


def _json_text(obj: Any) -> str:
    """``obj`` as JSON text; NaN and infinities are written (as ``NaN``, ``Infinity``) so that
    validation names them."""
    try:
        return json.dumps(obj, default=_plain, allow_nan=True)
    except RecursionError:
        raise ScenarioError("scenario data nested too deeply") from None
    except (TypeError, ValueError) as exc:  # a key that is not a string, a table holding itself
        raise ScenarioError(f"scenario data is not what a TOML file holds: {exc}") from None


def _plain(obj: Any) -> Any:
    if isinstance(obj, BaseModel):
        return obj.model_dump()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    if hasattr(obj, "tolist"):  # NumPy arrays and scalars
        return obj.tolist()
    if hasattr(obj, "isoformat"):  # TOML dates and times
        return obj.isoformat()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=repr)
    return repr(obj)


# --------------------------------------------------------------------------- loading

def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped in the package."""
    root = resources.files("etsmc") / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario from a path, or by the name of a shipped scenario (``"exp1_case1"``)."""
    shipped = ", ".join(shipped_scenarios())
    if not str(name_or_path).strip():
        raise ScenarioError(f"empty scenario path: give a .toml file or a shipped name ({shipped})")
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        if str(name_or_path) in shipped_scenarios():
            res = resources.files("etsmc") / "scenarios" / f"{name_or_path}.toml"
            return parse_scenario(res.read_bytes(), source=f"<shipped {name_or_path}>",
                                  base_dir=str(resources.files("etsmc") / "scenarios"))
        raise ScenarioError(f"{name_or_path}: no such file and no shipped scenario of that name "
                            f"(shipped: {shipped})")
    try:
        if path.is_dir():
            raise ScenarioError(f"{path}: is a directory, not a scenario file")
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{path}: {size:,} bytes, too large for a scenario file (at most "
                                f"{MAX_FILE_BYTES:,})")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: file not found") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read ({exc.strerror or exc})") from None
    data = _toml(raw, str(path))
    if not data:  # every key has a default: an empty file would run a scenario nobody wrote
        raise ScenarioError(f"{path}: empty scenario file: it sets no key (0 bytes, or only "
                            "comments and blank lines); start from a shipped one with 'etsmc "
                            "scenarios --copy NAME FILE'")
    return parse_scenario(data, source=str(path), base_dir=str(path.resolve().parent))


def parse_scenario(text: str | bytes | Mapping[str, Any], source: str = "<string>",
                   base_dir: str | None = None) -> Scenario:
    """A validated scenario from TOML text or from the same data as Python values.

    Parameters
    ----------
    text
        TOML text (``bytes`` must be UTF-8), or plain data as a TOML file gives it: a mapping of
        sections (tables as dicts, arrays as lists or tuples, ``{"surface": {"xi": 0.3}}``).
        Either is validated in the same way (unknown keys, types, ranges, cross-checks).
    source
        The name that errors give the scenario (a file name).
    base_dir
        Folder in which a relative file of the scenario (a recorded path) is found.

    Raises
    ------
    ScenarioError
        One line naming ``source``, the key and the problem; also for a ``text`` of any other
        type.
    """
    if isinstance(text, Mapping):
        data = dict(text)
    elif isinstance(text, (str, bytes, bytearray)):
        data = _toml(text, source)
    else:
        raise ScenarioError(f"{source}: expected TOML text (str or bytes) or a mapping of "
                            f"sections (a dict), got {_show(text)}")
    try:
        return _validated(data, source, base_dir)
    except ScenarioError as exc:
        if str(exc).startswith(source):
            raise
        raise ScenarioError(f"{source}: {exc}") from None


def parse_section(name: str, value: Any, source: str = "<string>") -> Any:
    """Section ``name`` of a scenario (``"controller"``, ``"surface"``, ...) on its own.

    Parameters
    ----------
    name
        A top-level section of :class:`Scenario`.
    value
        A record of that section (``ProposedController(k=2.0)``), returned as it is, or its table
        as plain data (``{"kind": "fsmc", "k1": 2.0}``, a file's ``[controller]`` table; without
        ``kind``, the article's component), validated strictly as a file's section is. The
        scenario-wide cross-checks, which involve other sections, do not run.
    source
        What errors name first (the caller).

    Raises
    ------
    ScenarioError
        One line: ``source: controller.k must satisfy k > 0, got -1``, or, for a value that is
        neither a record of the section nor a dict, the records it takes.
    """
    adapter = _section_adapter(name)
    table = isinstance(value, Mapping)
    try:
        if table:
            try:
                value = _current_table(name, value, source)
            except ScenarioError as exc:
                raise ScenarioError(f"{source}: {exc}") from None
            return adapter.validate_json(_json_text(dict(value)), strict=True)
        return adapter.validate_python(value, strict=True)
    except ValidationError as exc:
        error = exc
    if table:  # the message of a file's section, its keys named from the top of the scenario
        _validated({name: dict(value)}, source)
        raise ScenarioError(f"{source}: {name}: {format_validation_error(error)}")
    kinds = _section_kinds().get(name)
    records = (", ".join(cls.__name__ for cls in kinds.values()) if kinds
               else getattr(Scenario.model_fields[name].annotation, "__name__", name))
    got = _show(value) if value is None or isinstance(value, (bool, int, float, str, list)) \
        else f"an object of type {type(value).__name__}"
    raise ScenarioError(f"{source}: {name} must be a record of [{name}] ({records}) or a dict of "
                        f"its keys, got {got}")


def _toml(text: str | bytes | bytearray, source: str) -> dict[str, Any]:
    """The data of TOML ``text`` (``bytes`` must be UTF-8)."""
    if isinstance(text, (bytes, bytearray)):
        text = _decode(bytes(text), source)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: malformed TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: malformed TOML: nested too deeply") from None


def _decode(raw: bytes, source: str) -> str:
    """UTF-8 text of a scenario file (a leading byte-order mark is dropped)."""
    if b"\x00" in raw:
        raise ScenarioError(f"{source}: a binary file, not TOML text (it holds NUL bytes)")
    raw = raw.removeprefix(codecs.BOM_UTF8)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ScenarioError(f"{source}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at line "
                            f"{line}, column {column}); save the file as UTF-8") from None


# --------------------------------------------------------------------------- older names

def _renames(section: str, table: Any) -> Mapping[str, str | tuple[str, ...]]:
    """The older key names of section ``section``'s record, of the kind ``table`` names: a
    record's ``renamed`` table ``{older: current}``, ``current`` a name or, for one key that
    became several (``beta`` -> ``beta1``, ``beta2``), a tuple of names."""
    if section == "surface":
        return getattr(SurfaceParams, "renamed", {})
    if section not in DEFAULT_KINDS:
        return {}
    kind = table.get("kind", DEFAULT_KINDS[section]) if isinstance(table, Mapping) else \
        getattr(table, "kind", None)
    if not isinstance(kind, str):  # validation names a kind of the wrong type
        return {}
    cls = components.kinds(section).get(kind)
    return getattr(cls, "renamed", {}) if cls is not None else {}


def _warn_renamed(older: str, current: tuple[str, ...], where: str | None = None) -> None:
    at = f"{where}: " if where else ""
    warnings.warn(f"{at}{older} is the older name of {' and '.join(current)}; the older name "
                  "goes in the next release", FutureWarning, stacklevel=4)  # shown to end users


def current_keys(path: str, data: Mapping[str, Any] | None = None,
                 where: str | None = None) -> tuple[str, ...]:
    """Dotted key ``path`` under the current names (:func:`_renames`): itself, or, for an older
    name, its current name (several for a key that became several: ``controller.beta`` ->
    ``controller.beta1``, ``controller.beta2``; ``controller.beta.1`` -> ``controller.beta2``),
    with a ``FutureWarning``. ``data`` (a scenario's plain data or a :class:`Scenario`) says the
    section's kind; without it, the section's default kind."""
    keys = path.split(".")
    if len(keys) < 2:
        return (path,)
    table = (data.get(keys[0]) if isinstance(data, Mapping) else getattr(data, keys[0], None))
    current = _renames(keys[0], table if table is not None else {}).get(keys[1])
    if current is None:
        return (path,)
    rest = keys[2:]
    if isinstance(current, str):
        names: tuple[str, ...] = (current,)
    elif rest and rest[0].isdigit() and int(rest[0]) < len(current):
        names, rest = (current[int(rest[0])],), rest[1:]
    else:
        names = tuple(current)
    out = tuple(".".join([keys[0], name, *rest]) for name in names)
    _warn_renamed(path, out, where)
    return out


def _current_table(section: str, table: Mapping[str, Any],
                   where: str | None = None) -> Mapping[str, Any]:
    """Section ``table`` (plain data) with each older key moved to its current name(s), with a
    ``FutureWarning``; a key that became several takes an array of as many values, or one
    value for all (``beta = 3`` -> ``beta1 = beta2 = 3``). The older name wins over a current one
    given beside it (so :meth:`Scenario.replace` with an older name changes the value)."""
    renames = _renames(section, table)
    if not renames or not any(k in table for k in renames):
        return table
    out = dict(table)
    for older, current in renames.items():
        if older not in out:
            continue
        value = out.pop(older)
        if isinstance(current, str):
            out[current] = value
        else:
            values = list(value) if isinstance(value, (list, tuple)) else [value] * len(current)
            if len(values) != len(current):
                raise ScenarioError(f"{section}.{older} (the older name of "
                                    f"{', '.join(f'{section}.{c}' for c in current)}) must be a "
                                    f"number or an array of {len(current)} numbers, got "
                                    f"{_show(value)}")
            out.update(zip(current, values, strict=True))
        _warn_renamed(f"{section}.{older}", tuple(f"{section}.{c}" for c in
                                                   ((current,) if isinstance(current, str)
                                                    else current)), where)
    return out


def _current_names(data: Mapping[str, Any], where: str | None = None) -> Mapping[str, Any]:
    """Scenario ``data`` (plain data) under the current key names: each section's older keys
    (:func:`_current_table`) and the keys a Monte Carlo variation names (:func:`current_keys`).
    Returns ``data`` itself when nothing is older (the common case costs a few lookups)."""
    out = None
    for section, table in data.items():
        if isinstance(table, Mapping):
            new = _current_table(section, table, where)
            if new is not table:
                out = dict(data) if out is None else out
                out[section] = new
    mc = data.get("montecarlo")
    vary = mc.get("vary") if isinstance(mc, Mapping) else None
    if isinstance(vary, list):
        renamed, changed = [], False
        for i, v in enumerate(vary):
            if not (isinstance(v, Mapping) and isinstance(v.get("key"), str)):
                renamed.append(v)
                continue
            keys = current_keys(v["key"], out or data, where)
            if len(keys) > 1:
                raise ScenarioError(f"montecarlo.vary.{i}.key = {v['key']!r} names "
                                    f"{' and '.join(keys)}: vary each on its own")
            changed |= keys[0] != v["key"]
            renamed.append({**v, "key": keys[0]})
        if changed:
            out = dict(data) if out is None else out
            out["montecarlo"] = {**mc, "vary": renamed}
    return data if out is None else out


# --------------------------------------------------------------------------- messages

def _section_kinds() -> dict[str, dict[str, type]]:
    """Every component section's kinds: ``{section: {kind: record class}}``."""
    return {role: {cls.kind: cls for cls in _registered(role)} for role in components.ROLES}


def format_validation_error(exc: ValidationError) -> str:
    """One clause per problem, joined by ``; ``: ``key must satisfy <range>, got <value>``,
    ``key is not a key of [section]; allowed: ...`` and so on."""
    parts = []
    for err in exc.errors():
        field = _field_at(err["loc"])
        key = field.key
        msg = err["msg"].removeprefix("Value error, ")
        kind, got = err["type"], err.get("input")
        rng = field.range_text()
        if kind == "extra_forbidden" or kind == "unexpected_keyword_argument":
            parent = _field_at(err["loc"][:-1])
            names = parent.field_names()
            where = f"[{parent.key}]" if parent.key else "a scenario"
            text = f"is not a key of {where}" + (f"; allowed: {', '.join(names)}" if names else "")
            other = [k for k, cls in _section_kinds().get(parent.key, {}).items()
                     if key.rsplit(".", 1)[-1] in getattr(cls, "__pydantic_fields__", {})]
            if other:
                text += (f" (it is a key of [{parent.key}] kind = "
                         + " or ".join(repr(k) for k in other) + ")")
        elif kind in ("missing", "missing_keyword_argument") and isinstance(err["loc"][-1], int):
            field = _field_at(err["loc"][:-1])  # a short array: name the array, not its item
            key = field.key
            text = f"must be an array of {field.tuple_length()} numbers, got {_show(got)}"
        elif kind in ("missing", "missing_keyword_argument"):
            text = "is required"
        elif kind == "union_tag_invalid":
            key = f"{key}.kind" if key else "kind"
            text = f"must be one of {err['ctx']['expected_tags']}, got {_show(got.get('kind'))}"
            text += _broken_plugins() or (" (a plug-in's kind? install its package, or name its "
                                          "module or file in ETSMC_PLUGINS)")
        elif kind in ("dataclass_exact_type", "tuple_type") and isinstance(got, (dict, list)):
            # Python construction (Scenario(...)) takes records and tuples, not plain data.
            what = "tuple" if kind == "tuple_type" else f"{field.annotation.__name__} record"
            text = (f"must be a {what}, got {_show(got)} (plain data goes through "
                    "Scenario.model_validate or Scenario.replace)")
        elif kind in ("union_tag_not_found", "model_type", "model_attributes_type",
                      "dataclass_type", "dataclass_exact_type", "dict_type"):
            text = f"must be a table, got {_show(got)}"
        elif kind == "finite_number":
            text = f"must be a finite number{' satisfying ' + rng if rng else ''}, got {_show(got)}"
        elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            text = f"must satisfy {rng or msg}, got {_show(got)}"
        elif kind in ("float_type", "float_parsing"):
            text = f"must be a number{' satisfying ' + rng if rng else ''}, got {_show(got)}"
        elif kind in ("int_type", "int_parsing", "int_from_float"):
            shown = repr(got) if isinstance(got, float) else _show(got)  # 1.0, not 1
            text = f"must be an integer{' satisfying ' + rng if rng else ''}, got {shown}"
        elif kind in ("string_type", "str_type"):
            text = f"must be a string, got {_show(got)}"
        elif kind == "literal_error":
            allowed = field.literal_values() or err.get("ctx", {}).get("expected", "")
            text = f"must be one of {allowed}, got {_show(got)}"
            if key.endswith(".kind"):
                text += _broken_plugins()
        elif kind in ("tuple_type", "list_type", "too_long", "too_short"):
            n = field.tuple_length()
            text = (f"must be an array of {n} numbers" if n else "must be an array") \
                + f", got {_show(got)}"
        elif kind == "value_error":
            text = msg
            if key and not msg.startswith(key):
                text = f"{key}: {msg}"
            parts.append(text)
            continue
        else:
            text = f"{msg}, got {_show(got)}"
        parts.append(f"{key or '<top>'} {text}")
    return "; ".join(dict.fromkeys(parts))  # pydantic repeats an error per union member


def _num(x: float | int) -> str:
    """A number as a person would write it: ``0``, ``1``, ``0.5``, ``1e-09``."""
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x) if isinstance(x, (int, float)) else str(x)


def _round(x: float) -> float:
    """``x`` to 12 significant digits (``-0.1``, not ``-0.09999999999999998``)."""
    return float(f"{x:.12g}")


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def _show(value: Any) -> str:
    """A value as it would appear in a TOML file, with its type when that is the problem."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, (int, float)):
        return {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan" if value != value
                                                        else _num(value))
    if isinstance(value, str):
        return f"{value!r} (a string)"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        text = json.dumps(value)
        return text if len(text) <= 60 else text[:57] + "..."
    return repr(value)


@dataclasses.dataclass(frozen=True)
class _Field:
    """What a validation-error location points at in the schema."""

    key: str
    annotation: Any = None
    metadata: tuple = ()

    def bounds(self) -> dict[str, float]:
        out = {}
        for m in self.metadata:
            for name in ("gt", "ge", "lt", "le"):
                if isinstance(m, getattr(annotated_types, name.capitalize())):
                    out[name] = getattr(m, name)
        return out

    def range_text(self) -> str:
        """``0 < xi < 1``, ``k > 0``, ``0 <= loss <= 1``; empty when unbounded."""
        b = self.bounds()
        name = next((p for p in reversed(self.key.split(".")) if not p.isdigit()), self.key)
        lower = (f"{_num(b['gt'])} < " if "gt" in b else f"{_num(b['ge'])} <= " if "ge" in b
                 else "")
        upper = (f" < {_num(b['lt'])}" if "lt" in b else f" <= {_num(b['le'])}" if "le" in b
                 else "")
        if not lower and not upper:
            return ""
        if lower and not upper:  # "k > 0" reads better than "0 < k"
            op = ">" if "gt" in b else ">="
            return f"{name} {op} {_num(b.get('gt', b.get('ge')))}"
        return f"{lower}{name}{upper}"

    def contains(self, x: float) -> bool:
        b = self.bounds()
        return (("gt" not in b or x > b["gt"]) and ("ge" not in b or x >= b["ge"])
                and ("lt" not in b or x < b["lt"]) and ("le" not in b or x <= b["le"]))

    def field_names(self) -> list[str]:
        return list(_fields_of(self.annotation))

    def literal_values(self) -> str:
        if get_origin(self.annotation) is Literal:
            return ", ".join(repr(v) for v in get_args(self.annotation))
        return ""

    def tuple_length(self) -> int:
        args = get_args(self.annotation)
        return len(args) if get_origin(self.annotation) is tuple and ... not in args else 0


@functools.lru_cache(maxsize=256)
def _fields_of(tp: Any) -> dict[str, FieldInfo]:
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return dict(tp.model_fields)
    return dict(getattr(tp, "__pydantic_fields__", {}) or {})


def _unwrap(tp: Any, metadata: list) -> Any:
    """Strip ``Annotated`` (collecting its constraints into ``metadata``) and ``X | None``."""
    while True:
        if get_origin(tp) is Annotated:
            tp, *extra = get_args(tp)
            for m in extra:
                metadata.extend(m.metadata if isinstance(m, FieldInfo) else [m])
            continue
        if _is_union(tp):
            members = [a for a in get_args(tp) if a is not type(None)]
            if len(members) == 1:
                tp = members[0]
                continue
        return tp


def _broken_plugins() -> str:
    """``"; why"`` for each plug-in that failed to load (:func:`etsmc.components.broken`): the
    kind a scenario names may be one of theirs."""
    return "".join(f"; {why}" for why in components.broken().values())


def _is_union(tp: Any) -> bool:
    return get_origin(tp) in (Union, types.UnionType)


@functools.lru_cache(maxsize=1024)
def _field_at(loc: tuple) -> _Field:
    """The schema item at a validation-error location; union tags (``controller.proposed.k``)
    are dropped from the key (``controller.k``)."""
    tp: Any = Scenario
    metadata: list = []
    key: list[str] = []
    for part in loc:
        tp = _unwrap(tp, metadata)
        if _is_union(tp):  # a discriminated component: the part is its tag
            tp = next((m for m in (_unwrap(a, []) for a in get_args(tp))
                       if getattr(m, "kind", None) == part), None)
            if tp is None:
                return _Field(".".join([*key, str(part)]))
            continue
        key.append(str(part))
        metadata = []
        if isinstance(part, int) or (isinstance(part, str) and part.isdigit()):
            args = get_args(tp)
            if get_origin(tp) is tuple and args:
                tp = args[0] if ... in args else args[min(int(part), len(args) - 1)]
            elif args:
                tp = args[0]
            else:
                return _Field(".".join(key))
            continue
        info = _fields_of(tp).get(part)
        if info is None:
            return _Field(".".join(key))
        tp, metadata = info.annotation, list(info.metadata)
    tp = _unwrap(tp, metadata)
    return _Field(".".join(key), tp, tuple(metadata))


# --------------------------------------------------------------------------- Monte Carlo

def _check_variation(sc: Scenario, i: int, v: Variation) -> None:
    """Variation ``i`` names a real-valued key outside the fixed sections and keeps it within its
    allowed range over the whole support of its distribution."""
    at = f"montecarlo.vary.{i}.key = {v.key!r}"
    keys = v.key.split(".")
    if keys[0] in FIXED_SECTIONS or keys[-1] == "kind":
        raise ValueError(f"{at}: the reference, the simulation grid, the metric definitions, "
                         "the study and component kinds cannot vary")
    loc: list[Any] = []
    node: Any = sc
    for k in keys:
        if isinstance(node, (list, tuple)):
            if not (k.isdigit() and int(k) < len(node)):
                raise ValueError(f"{at}: no such key in the scenario ({'.'.join(loc)} has "
                                 f"{len(node)} item(s))")
            node = node[int(k)]
        elif k in _fields_of(type(node)):
            if keys[0] in DEFAULT_KINDS and len(loc) == 1:
                loc.append(node.kind)
            node = getattr(node, k)
        else:
            raise ValueError(f"{at}: no such key in the scenario")
        loc.append(k)
    if v.dist == "disc_pose":
        return
    if isinstance(node, bool) or not isinstance(node, float):
        what = ("an integer: only real-valued keys can vary" if isinstance(node, int)
                and not isinstance(node, bool) else "not a number")
        raise ValueError(f"{at}: {what}")
    field = _field_at(tuple(loc))
    lo, hi = v.support(node)
    finite = math.isfinite(lo) and math.isfinite(hi)
    inside = field.contains(lo) and field.contains(hi)
    if inside and (finite or v.dist == "normal"):
        return
    # The message, built only on failure (this check runs for every Monte Carlo run).
    rng = field.range_text()
    drawn = (f"{v.dist}(mean {_num(v.mean)}, std {_num(v.std)})" if v.dist == "normal"
             else f"{v.dist} on [{_num(v.low)}, {_num(v.high)}]")
    if v.dist == "normal" and v.std > 0.0 and (v.low is not None or v.high is not None):
        a, b = v.draw_support()
        drawn += f" truncated to [{_show(a)}, {_show(b)}]"
    how = {"set": "", "scale": f" times the nominal {_num(node)}",
           "offset": f" plus the nominal {_num(node)}"}[v.mode]
    span = f"[{_show(_round(lo))}, {_show(_round(hi))}]"
    if inside:
        raise ValueError(f"{at}: {drawn}{how} reaches {span}, not finite numbers")
    if not finite:
        raise ValueError(f"{at}: {drawn}{how} is unbounded ({span}) but {field.key} must "
                         f"satisfy {rng}; give low/high to truncate it")
    raise ValueError(f"{at}: {drawn}{how} gives values in {span}, leaving {rng}")


__all__ = [
    "BYTES_PER_STEP",
    "MAX_FILE_BYTES",
    "MAX_STEPS",
    "Scenario",
    "ScenarioError",
    "Variation",
    "format_validation_error",
    "load_scenario",
    "parse_scenario",
    "parse_section",
    "shipped_scenarios",
]
