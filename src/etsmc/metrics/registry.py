"""Every metric of a run, declared once: name, unit, definition, where it goes in
``metrics.json`` and how an axis shows it.

The order of :data:`METRICS` is the layout of a metric row: :data:`M` names each metric's offset
(``row[M.iae_x]``), and the one compiled reducer :func:`etsmc.metrics.kernels.run_metrics_k` fills
a row from a run's logs. A single run's ``metrics.json``, the Monte Carlo batch and ``runs.csv``,
the summaries, the tuning objectives and limits, the benchmark's columns and the axis names of the
figures are all read from this list; nothing else defines a metric.

Definitions (the article defines none of IAE, MAX or the settling time: article notes, item 8,
written into ``docs/reproduction.md``; each parameter is a field of
:class:`etsmc.metrics.params.MetricsParams`):

- the **steady-state window** is every logged ``t_k = k dt >= steady_start`` (to 1e-12 s);
- **IAE** is ``int_0^T |e| dt`` by the trapezoidal rule on the logged samples;
- **MAX** is ``max |e|`` over the steady-state window (undefined when the window is empty or
  holds a ``nan``);
- the **settling time** is the smallest logged ``t_s`` after which ``|e| <= band`` at every logged
  sample, with ``band = settle_band`` if set, else ``max(settle_fraction max |e|, 1e-12)``,
  provided the error stays there for at least ``settle_hold`` seconds to the end of the run and at
  least one sample follows ``t_s``; otherwise the error has not settled (undefined);
- the **command** is held over each step, so the last logged command is never applied: energy and
  saturation are sums over the applied steps ``k < n - 1``; the peaks are over every logged
  sample, as the figures draw them.

An undefined value is ``nan`` in a row and ``None`` (``null``) in JSON.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    """One number of a run."""

    key: str
    """Name in ``runs.csv``, the tuning objectives and limits, the benchmark."""
    unit: str
    """Unit (``""``: dimensionless or a count)."""
    definition: str
    """One line, as the docs and ``etsmc tune --help`` print it."""
    json: tuple[str, ...]
    """Where ``metrics.json`` holds it (``("E_x", "iae")``)."""
    axis: str
    """An axis label (mathtext)."""
    group: str
    """``error``, ``command``, ``events``, ``observer`` or ``run``."""
    count: bool = False
    """An integer count (written as an integer in JSON)."""


def _errors(sym: str, name: str, unit: str, axis: str) -> tuple[Metric, ...]:
    key = name.removeprefix("E_")
    return (
        Metric(f"iae_{key}", f"{unit} s", f"IAE of {name}: trapezoidal integral of |{name}| over "
               "the run", (name, "iae"), rf"IAE of ${axis}$ ({unit} s)", "error"),
        Metric(f"max_{key}", unit, f"MAX of {name}: max |{name}| over t >= steady_start",
               (name, "max"), rf"steady-state $|{axis}|$ ({unit})", "error"),
        Metric(f"settling_time_{key}", "s", f"settling time of {name} (the band of "
               "[metrics]; undefined if it never settles)", (name, "settling_time"),
               rf"settling time of ${axis}$ (s)", "error"),
    )


METRICS: tuple[Metric, ...] = (
    *_errors("x", "E_x", "m", "E_x"),
    *_errors("y", "E_y", "m", "E_y"),
    *_errors("theta", "E_theta", "rad", r"E_\theta"),
    Metric("iae", "m s", "IAE of E_x plus IAE of E_y", ("iae",),
           r"IAE of $E_x$ + IAE of $E_y$ (m s)", "error"),
    Metric("settling_time", "s", "the later of the settling times of E_x and E_y (undefined if "
           "either never settles)", ("settling_time",), "settling time of $E_x, E_y$ (s)", "error"),
    Metric("position_error", "m", "steady-state position error: max sqrt(E_x^2 + E_y^2) over "
           "t >= steady_start", ("position_error",),
           r"steady-state position error $\max\,\sqrt{E_x^2 + E_y^2}$ (m)", "error"),
    Metric("rms_position_error", "m", "steady-state RMS position error: sqrt of the mean of "
           "E_x^2 + E_y^2 over t >= steady_start", ("rms_position_error",),
           r"steady-state RMS position error $\sqrt{\overline{E_x^2 + E_y^2}}$ (m)", "error"),
    Metric("initial_position_error", "m", "sqrt(E_x^2 + E_y^2) at t = 0",
           ("initial_position_error",), "initial position error (m)", "error"),
    Metric("energy", "", "control energy (4.9) of the commanded V_c: sum of ||V_c|| dt over the "
           "applied steps (mixed units, as the article)", ("energy",),
           "control energy (4.9), commanded", "command"),
    Metric("energy_applied", "", "control energy (4.9) of the applied command (after the "
           "actuator's limits and faults)", ("energy_applied",),
           "control energy (4.9), applied", "command"),
    Metric("peak_v", "m/s", "largest commanded |v|", ("actuator", "peak_commanded", "v"),
           "peak commanded $|v|$ (m/s)", "command"),
    Metric("peak_omega", "rad/s", "largest commanded |omega|",
           ("actuator", "peak_commanded", "omega"), r"peak commanded $|\omega|$ (rad/s)",
           "command"),
    Metric("peak_v_applied", "m/s", "largest applied |v|", ("actuator", "peak_applied", "v"),
           "peak applied $|v|$ (m/s)", "command"),
    Metric("peak_omega_applied", "rad/s", "largest applied |omega|",
           ("actuator", "peak_applied", "omega"), r"peak applied $|\omega|$ (rad/s)", "command"),
    Metric("time_saturated", "s", "time during which the applied command differed from the "
           "commanded one (limits or faults; round-off below 1e-12 relative is not a difference)",
           ("actuator", "saturated_time"), "time saturated (s)", "command"),
    Metric("saturated_fraction", "", "time_saturated as a share of the run",
           ("actuator", "saturated_fraction"), "share of the run saturated", "command"),
    Metric("tv_v", "m/s^2", "chattering of v: total variation of the commanded v per second "
           "over t >= steady_start", ("chattering", "tv_v"), r"total variation of $v$ (m/s$^2$)",
           "command"),
    Metric("tv_omega", "rad/s^2", "chattering of omega: total variation of the commanded omega "
           "per second over t >= steady_start", ("chattering", "tv_omega"),
           r"total variation of $\omega$ (rad/s$^2$)", "command"),
    Metric("transmissions", "", "samples sent to the controller (events; t = 0 included)",
           ("transmissions", "events"), "transmissions", "events", count=True),
    Metric("transmissions_per_minute", "1/min", "events per minute of the run",
           ("transmissions", "per_minute"), "transmissions per minute", "events"),
    Metric("lost", "", "samples sent and lost by the channel", ("transmissions", "lost"),
           "lost samples", "events", count=True),
    Metric("inter_event_min", "s", "shortest time between two events (undefined with fewer "
           "than two)", ("transmissions", "inter_event", "min"), "shortest inter-event time (s)",
           "events"),
    Metric("inter_event_mean", "s", "mean time between two events",
           ("transmissions", "inter_event", "mean"), "mean inter-event time (s)", "events"),
    Metric("inter_event_max", "s", "longest time between two events",
           ("transmissions", "inter_event", "max"), "longest inter-event time (s)", "events"),
    Metric("est_err_1", "m/s", "max |d_1 - d_hat_1| over t >= steady_start",
           ("observer", "est_err_1"), r"steady-state $|d_1 - \hat d_1|$ (m/s)", "observer"),
    Metric("est_err_2", "rad/s", "max |d_2 - d_hat_2| over t >= steady_start",
           ("observer", "est_err_2"), r"steady-state $|d_2 - \hat d_2|$ (rad/s)", "observer"),
    Metric("tv_dhat_1", "m/s^2", "total variation of d_hat_1 per second over t >= steady_start",
           ("observer", "tv_dhat_1"), r"total variation of $\hat d_1$ (m/s$^2$)", "observer"),
    Metric("tv_dhat_2", "rad/s^2", "total variation of d_hat_2 per second over t >= "
           "steady_start", ("observer", "tv_dhat_2"), r"total variation of $\hat d_2$ (rad/s$^2$)",
           "observer"),
    Metric("dhat_max_1", "m/s", "max |d_hat_1| over t >= steady_start", ("observer", "dhat_max_1"),
           r"steady-state $|\hat d_1|$ (m/s)", "observer"),
    Metric("dhat_max_2", "rad/s", "max |d_hat_2| over t >= steady_start",
           ("observer", "dhat_max_2"), r"steady-state $|\hat d_2|$ (rad/s)", "observer"),
    Metric("r_end_1", "m/s", "the observer's switching gain r_1 (3.23) at the end of the run "
           "(undefined for an observer without one)", ("observer", "r_end_1"),
           "final $r_1$ (m/s)", "observer"),
    Metric("r_end_2", "rad/s", "the observer's switching gain r_2 (3.23) at the end of the run",
           ("observer", "r_end_2"), "final $r_2$ (rad/s)", "observer"),
)
"""Every metric; the order is the layout of a metric row (:data:`M`)."""

Layout = namedtuple("Layout", [m.key for m in METRICS])
M = Layout(*range(len(METRICS)))
"""Offset of each metric in a row: ``row[M.position_error]`` (a constant of compiled code)."""
N_METRICS = len(METRICS)
BY_KEY: dict[str, Metric] = {m.key: m for m in METRICS}

ALIASES = {"heading_error": "max_theta", "events": "transmissions"}
"""Older names of a metric, still accepted where a metric is named (``[tune]``), with a
deprecation warning (they go in the next release)."""


def metric(key: str) -> Metric:
    """The metric named ``key`` (an alias of :data:`ALIASES` gives its metric); ``KeyError``
    for an unknown name."""
    return BY_KEY[ALIASES.get(key, key)]


def markdown_table() -> str:
    """Every metric as a Markdown table (name, unit, definition, place in ``metrics.json``): the
    table of ``docs/metrics.md``, which a test keeps equal to this."""
    cell = lambda s: s.replace("|", "\\|")
    rows = ["| metric | unit | definition | in `metrics.json` |", "|---|---|---|---|"]
    rows += [f"| `{m.key}` | {cell(m.unit) or '-'} | {cell(m.definition)} | "
             f"`{'.'.join(m.json)}` |" for m in METRICS]
    return "\n".join(rows) + "\n"


def axis_name(key: str) -> str:
    """The axis label of a metric."""
    return metric(key).axis


__all__ = ["ALIASES", "BY_KEY", "METRICS", "N_METRICS", "M", "Metric", "axis_name",
           "markdown_table", "metric"]
