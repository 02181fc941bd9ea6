"""Scenario files: a validated TOML description of one simulation.

A scenario covers every parameter of plant, reference, disturbance, surface, observer,
controller, trigger, integrator and metrics; every key is checked (unknown keys, types, ranges)
and any problem is reported as a :class:`ScenarioError` whose message names the file, the key and
the allowed values, in one line. The article's scenarios ship inside the package
(``etsmc/scenarios/*.toml``) and are loaded by name.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from etsmc.controllers import (
    CONTROLLERS,
    FCController,
    FSMCController,
    NathController,
    ProposedController,
    ProposedETController,
)
from etsmc.metrics import MetricsParams
from etsmc.observers import OBSERVERS, AdaptiveObserver, Do1Observer, Do2Observer, NullObserver
from etsmc.params import Positive
from etsmc.signals import Signal
from etsmc.surface import SurfaceParams
from etsmc.triggers import TRIGGERS, ArticleTrigger, EveryStep, NathTrigger, Periodic


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message is one line naming file, key and problem."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Sinusoid(_Model):
    """One term ``amplitude sin(frequency t + phase)``."""

    amplitude: float
    frequency: float = Field(ge=0.0, description="angular frequency, rad/s")
    phase: float = Field(0.0, description="rad")


class SignalSpec(_Model):
    """A constant plus a sum of sinusoids."""

    constant: float = 0.0
    sinusoids: list[Sinusoid] = Field(default_factory=list)

    def channel(self) -> tuple[float, list[tuple[float, float, float]]]:
        return self.constant, [(s.amplitude, s.frequency, s.phase) for s in self.sinusoids]


class SimulationSpec(_Model):
    dt: Positive = 0.01
    """Fixed step, s (Experiment 1: 0.01 s)."""
    duration: Positive = 60.0
    """Horizon, s (Experiment 1: 60 s)."""
    integrator: Literal["euler", "rk4"] = "rk4"
    """Plant integrator (the article does not name one)."""
    max_error: Positive = 100.0
    """Divergence bound on ``|E_x|`` and ``|E_y|``, m: the run stops beyond it."""
    on_violation: Literal["warn", "error"] = "warn"
    """What a violated condition of the theory checks (:mod:`etsmc.checks`) does before a run:
    ``"warn"`` prints one line per condition and runs; ``"error"`` refuses to run (exit 2)."""

    @model_validator(mode="after")
    def _dt_within_duration(self):
        if self.dt > self.duration:
            raise ValueError(f"dt = {self.dt} must not exceed duration = {self.duration}")
        return self


class RobotSpec(_Model):
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """``q(0) = [x, y, theta]`` (m, m, rad)."""


class ReferenceSpec(_Model):
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """``q_r(0)`` (m, m, rad)."""
    v: SignalSpec = SignalSpec(constant=0.7)
    """``v_r(t)``, m/s."""
    omega: SignalSpec = SignalSpec(constant=0.6)
    """``omega_r(t)``, rad/s."""


class DisturbanceSpec(_Model):
    d1: SignalSpec = SignalSpec()
    """Disturbance on the linear velocity channel, m/s."""
    d2: SignalSpec = SignalSpec()
    """Disturbance on the angular velocity channel, rad/s."""

    def signal(self) -> Signal:
        return Signal.from_channels([self.d1.channel(), self.d2.channel()])


ObserverSpec = Annotated[AdaptiveObserver | Do1Observer | Do2Observer | NullObserver,
                         Field(discriminator="kind")]
ControllerSpec = Annotated[ProposedController | ProposedETController | FSMCController
                           | FCController | NathController,
                           Field(discriminator="kind")]
TriggerSpec = Annotated[EveryStep | Periodic | ArticleTrigger | NathTrigger,
                        Field(discriminator="kind")]


class ChannelSpec(_Model):
    """The sensor-to-controller link (beyond the article): packet loss and a fixed delay."""

    loss: float = Field(0.0, ge=0.0, le=1.0)
    """Probability that a sent sample is lost (independent per transmission)."""
    delay_steps: int = Field(0, ge=0)
    """Steps between an event and the moment its command takes effect."""
    seed: int = Field(0, ge=0)
    """Seed of the loss process (``numpy.random.default_rng``)."""


class Variation(_Model):
    """One varied input of a Monte Carlo study.

    ``key`` is a dotted path into the scenario (``"disturbance.d1.sinusoids.0.amplitude"``,
    ``"controller.k"``, ``"robot.initial_pose.2"``). ``dist`` draws a number: ``uniform`` on
    ``[low, high]``, ``normal(mean, std)``, ``loguniform`` on ``[low, high]``; ``mode`` applies it:
    ``set`` (the value), ``scale`` (nominal times the draw) or ``offset`` (nominal plus the draw).
    ``dist = "disc_pose"`` (``key = "robot.initial_pose"``) places the robot uniformly in a disc of
    ``radius`` around the reference's initial position with a heading uniform on
    ``[low, high]`` (rad).
    """

    key: str
    dist: Literal["uniform", "normal", "loguniform", "disc_pose"] = "uniform"
    mode: Literal["set", "scale", "offset"] = "set"
    low: float = 0.0
    high: float = 1.0
    mean: float = 0.0
    std: float = Field(1.0, ge=0.0)
    radius: float = Field(1.0, gt=0.0)

    @model_validator(mode="after")
    def _check(self):
        if self.dist in ("uniform", "loguniform", "disc_pose") and not self.low <= self.high:
            raise ValueError(f"low = {self.low} must not exceed high = {self.high}")
        if self.dist == "loguniform" and not self.low > 0.0:
            raise ValueError(f"loguniform needs low > 0, got {self.low}")
        if self.dist == "disc_pose" and self.key != "robot.initial_pose":
            raise ValueError("disc_pose applies to key = 'robot.initial_pose' only")
        return self


class MonteCarloSpec(_Model):
    """What a Monte Carlo study varies, and what counts as a success."""

    vary: list[Variation] = Field(default_factory=list)
    max_position_error: Positive = 0.01
    """Success: the run finished (status ok) and ``max sqrt(E_x^2 + E_y^2)`` over
    ``t >= metrics.steady_start`` is below this, m."""


DEFAULT_KINDS = {"observer": "adaptive", "controller": "proposed", "trigger": "every_step"}


class Scenario(_Model):
    """One simulation, as read from a scenario file."""

    name: str = "scenario"
    description: str = ""
    simulation: SimulationSpec = SimulationSpec()
    robot: RobotSpec = RobotSpec()
    reference: ReferenceSpec = ReferenceSpec()
    disturbance: DisturbanceSpec = DisturbanceSpec()
    surface: SurfaceParams = SurfaceParams()
    observer: ObserverSpec = AdaptiveObserver()
    controller: ControllerSpec = ProposedController()
    trigger: TriggerSpec = EveryStep()
    channel: ChannelSpec = ChannelSpec()
    metrics: MetricsParams = MetricsParams()
    montecarlo: MonteCarloSpec = MonteCarloSpec()

    @model_validator(mode="before")
    @classmethod
    def _default_kinds(cls, data):
        """A component table without ``kind`` gets the article's component."""
        if isinstance(data, dict):
            for section, kind in DEFAULT_KINDS.items():
                if isinstance(data.get(section), dict) and "kind" not in data[section]:
                    data = {**data, section: {"kind": kind, **data[section]}}
        return data

    def replace(self, **changes) -> Scenario:
        """A copy with top-level sections (or ``"section.key"`` paths) replaced, re-validated."""
        data = self.model_dump()
        for path, value in changes.items():
            keys = path.split(".")
            node = data
            for key in keys[:-1]:
                node = node[key]
            node[keys[-1]] = value
        return Scenario.model_validate(data)


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped in the package."""
    root = resources.files("etsmc") / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario from a path, or by the name of a shipped scenario (``"exp1_case1"``)."""
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        if str(name_or_path) in shipped_scenarios():
            res = resources.files("etsmc") / "scenarios" / f"{name_or_path}.toml"
            return parse_scenario(res.read_text(), source=f"<shipped {name_or_path}>")
        raise ScenarioError(f"{name_or_path}: no such file and no shipped scenario of that name "
                            f"(shipped: {', '.join(shipped_scenarios())})")
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: file not found") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_scenario(text, source=str(path))


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate TOML text; errors name ``source``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: malformed TOML: {exc}") from None
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {format_validation_error(exc)}") from None


def format_validation_error(exc: ValidationError) -> str:
    """One line per problem, joined by ``; ``: ``key.path: message (got value)``."""
    parts = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"] if not _is_union_tag(p))
        msg = err["msg"]
        if err["type"] in ("extra_forbidden", "unexpected_keyword_argument"):
            msg = "unknown key"
        elif err["type"] == "union_tag_invalid":
            msg = f"unknown kind; allowed: {err['ctx']['expected_tags']}"
        got = err.get("input")
        shown = "" if err["type"] in ("missing",) or isinstance(got, dict) else f" (got {got!r})"
        parts.append(f"{loc or '<top>'}: {msg}{shown}")
    return "; ".join(parts)


def _is_union_tag(part) -> bool:
    """Location parts that pydantic adds for union members and validators, not user keys."""
    return isinstance(part, str) and (part in set(OBSERVERS) | set(CONTROLLERS) | set(TRIGGERS)
                                      or part.startswith("function-"))
