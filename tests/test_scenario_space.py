"""The scenario space under test: ``etsmc run`` on drawn valid scenarios.

Every scenario the schema accepts (any duration from 1 s to 600 s, step, integrator, reference,
disturbance, observer, controller, trigger, switching function, channel, metrics parameters,
name, initial pose) must end honestly: exit 0 (ok, or degraded with a warning line) or 3
(diverged or singular; 2 only when the scenario asks ``on_violation = "error"``), no traceback,
standard JSON in every ``*.json``, a loadable ``result.npz`` with arrays of one length, the
printed status equal to ``result.json``'s, a warning when the reference violates Assumption 1,
and every figure written readable or skipped with a reason. The strategies are in
``strategies.py``; the known nasty cases are ``@example``s.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import re
import resource
import signal
import tempfile
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from strategies import scenarios, to_toml
from typer.testing import CliRunner

from etsmc.cli import app
from etsmc.config import Scenario, ScenarioError, parse_scenario
from etsmc.result import ARRAYS

FIGURES = ("position.png", "errors.png", "sliding.png", "inputs.png", "estimation.png")
STATUSES = ("ok", "degraded", "diverged", "singular")
MEMORY_HEADROOM = 4 * 2**30
"""Address space one run may add to the test process (a diverging run drawn with figures once
took 24 GB)."""
TIMEOUT_S = 60
FIGURE_MAX_STEPS = 20_000
"""Drawn runs with figures stay below this many steps (drawing costs more per step than the run);
the 10 s, 1 s, 20 s and 30 s examples cover the durations that broke figures before."""

COMMON = dict(deadline=None, derandomize=True, database=None, print_blob=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

TEN_SECONDS = {"simulation": {"duration": 10.0}}
STRAIGHT_LINE = {"simulation": {"duration": 20.0}, "reference": {"omega": {"constant": 0.0}}}
ONE_SECOND = {"simulation": {"duration": 1.0}}
DIVERGING = {"robot": {"initial_pose": [-1.0, -1.0, 0.0]},
             "simulation": {"max_error": 10.0, "dt": 0.1, "duration": 30.0}}
TEX_NAME = {"name": "50$ and $", "simulation": {"duration": 2.0}}
LONG_RUN = {"simulation": {"duration": 600.0, "dt": 0.01}}
LARGEST = {"simulation": {"duration": 600.0, "dt": 0.002},
           "reference": {"v": {"constant": 0.7, "sinusoids": [{"amplitude": 0.1, "frequency": 0.5}]}}}
"""300,000 steps, the most the test runs (drawn scenarios stay below ``strategies.MAX_STEPS``)."""


def _strict_constant(token: str) -> Any:
    raise ValueError(f"non-standard JSON token {token}")


def parse_strict_json(text: str) -> Any:
    """``json.loads`` that refuses ``NaN``, ``Infinity`` and ``-Infinity``."""
    return json.loads(text, parse_constant=_strict_constant)


@contextlib.contextmanager
def limits(seconds: int = TIMEOUT_S, headroom: int = MEMORY_HEADROOM) -> Iterator[None]:
    """Bound the address space and the wall time of what runs inside (in this process)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as fh:
        current = int(fh.read().split()[0]) * resource.getpagesize()
    cap = current + headroom
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)

    def on_alarm(signum: int, frame: Any) -> None:
        raise TimeoutError(f"run took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def omega_violates_assumption1(sc: Scenario) -> bool:
    """Whether ``omega_r(t)`` reaches zero or changes sign on the run's grid (so no ``g > 0`` with
    ``g < |omega_r|`` exists, Assumption 1)."""
    sim = sc.simulation
    n = max(1, int(round(sim.duration / sim.dt)))
    t = np.arange(n + 1) * sim.dt
    w = np.full_like(t, sc.reference.omega.constant)
    for s in sc.reference.omega.sinusoids:
        w += s.amplitude * np.sin(s.frequency * t + s.phase)
    sign = np.sign(w)
    return bool(np.any(sign == 0.0) or np.any(sign[:-1] != sign[1:]))


def warning_lines(output: str, name: str) -> list[str]:
    """Lines of ``output`` that carry a warning, the scenario's name (which may hold line breaks)
    replaced by ``<name>``."""
    text = output.replace(name, "<name>") if name else output
    return [line for line in text.splitlines() if re.search(r"warn", line, re.I)]


def warns_about_assumption1(output: str, name: str) -> bool:
    return any(re.search(r"Assumption 1|assumption1|omega|E_y", line)
               for line in warning_lines(output, name))


def run_cli(data: dict[str, Any], out: Path, figures: bool) -> tuple[Any, str]:
    """Write ``data`` as a scenario file and run ``etsmc run`` on it in-process."""
    text = to_toml(data)
    path = out.parent / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    args = ["run", str(path), "--out", str(out)] + ([] if figures else ["--no-figures"])
    with limits():
        result = CliRunner().invoke(app, args, catch_exceptions=True)
    return result, text


def check_run(data: dict[str, Any], figures: bool) -> None:
    """The property: an honest end, parseable files, consistent arrays and status."""
    text = to_toml(data)
    try:  # the strategy must draw valid scenarios only, as the loader reads them
        sc = parse_scenario(text, source="scenario.toml")
    except ScenarioError as exc:
        raise AssertionError(f"strategy drew an invalid scenario: {exc}\n{text}") from exc
    with tempfile.TemporaryDirectory(prefix="etsmc-space-") as tmp:
        out = Path(tmp) / "out"
        result, text = run_cli(data, out, figures)
        context = f"\n--- scenario.toml\n{text}--- output\n{result.output[-3000:]}"

        exc = result.exception
        if exc is not None and not isinstance(exc, SystemExit):
            tb = "".join(traceback.format_exception(*result.exc_info))
            raise AssertionError(f"uncaught {type(exc).__name__}: {exc}\n{tb[-4000:]}{context}")
        assert "Traceback" not in result.output, context
        allowed = {0, 3} | ({2} if sc.simulation.on_violation == "error" else set())
        assert result.exit_code in allowed, f"exit {result.exit_code}{context}"

        for f in sorted(out.glob("*.json")) if out.is_dir() else []:
            try:
                parse_strict_json(f.read_text(encoding="utf-8"))
            except ValueError as err:
                raise AssertionError(f"{f.name} is not standard JSON: {err}{context}") from err
        for f in sorted(out.glob("*.csv")) if out.is_dir() else []:
            rows = list(csv.reader(f.read_text(encoding="utf-8").splitlines()))
            assert rows and all(len(r) == len(rows[0]) for r in rows), f"{f.name} ragged{context}"
            for r in rows[1:]:
                for cell in r:
                    assert cell == "" or math.isfinite(float(cell)), \
                        f"{f.name}: non-finite cell {cell!r}{context}"
        leftovers = [f.name for f in out.iterdir() if f.name.endswith(".tmp")] \
            if out.is_dir() else []
        assert not leftovers, f"temporary files left: {leftovers}{context}"

        if result.exit_code == 2:  # refused by the theory checks: one error line, no run
            assert "error" in result.stderr and result.stderr.count("\n") >= 1, context
            return

        meta = parse_strict_json((out / "result.json").read_text(encoding="utf-8"))
        metrics = parse_strict_json((out / "metrics.json").read_text(encoding="utf-8"))
        assert meta["status"] in STATUSES, context
        finished = meta["status"] in ("ok", "degraded")
        assert (result.exit_code == 0) == finished, \
            f"exit {result.exit_code} with status {meta['status']}{context}"
        if meta["status"] == "degraded":
            assert meta["message"] and any(
                "degraded" in line for line in warning_lines(result.output, sc.name)), \
                f"degraded without a warning{context}"

        with np.load(out / "result.npz") as npz:
            arrays = {name: npz[name] for name in npz.files}
        assert set(ARRAYS) <= set(arrays), f"missing arrays {set(ARRAYS) - set(arrays)}{context}"
        n = len(arrays["t"])
        lengths = {name: a.shape[0] for name, a in arrays.items()}
        assert all(length == n for length in lengths.values()), f"lengths {lengths}{context}"
        assert meta["steps"] == n, context
        n_steps = max(1, int(round(sc.simulation.duration / sc.simulation.dt)))
        assert 1 <= n <= n_steps + 1, f"{n} samples for {n_steps} steps{context}"
        assert arrays["t"][0] == 0.0, context
        if n > 1:
            assert np.allclose(np.diff(arrays["t"]), sc.simulation.dt, rtol=1e-9, atol=1e-12), \
                context
        if finished:
            assert n == n_steps + 1, f"ok with {n} samples for {n_steps} steps{context}"
            for name in ("q", "E", "V"):
                assert np.all(np.isfinite(arrays[name])), f"ok with non-finite {name}{context}"
        assert metrics["transmissions"]["continuous"] == n, context
        events_csv = out / "result_events.csv"
        if events_csv.exists():
            rows = events_csv.read_text(encoding="utf-8").splitlines()[1:]
            assert len(rows) == int(np.count_nonzero(arrays["event"])), \
                f"{len(rows)} rows in result_events.csv for {np.count_nonzero(arrays['event'])} " \
                f"events{context}"
        assert 0 <= metrics["transmissions"]["events"] <= n, context

        printed = re.search(r": (\w+), (\d+) steps in ", result.stdout)
        assert printed, f"no status line{context}"
        assert printed.group(1) == meta["status"], \
            f"printed {printed.group(1)}, result.json {meta['status']}{context}"
        assert int(printed.group(2)) == n - 1, context

        if finished and omega_violates_assumption1(sc):
            assert warns_about_assumption1(result.output, sc.name), \
                f"omega_r reaches zero (Assumption 1) but no warning{context}"

        if figures:
            for name in FIGURES:
                png = out / name
                if png.exists():
                    import matplotlib.image

                    image = matplotlib.image.imread(png)
                    assert image.ndim == 3 and image.shape[0] > 0 and image.shape[1] > 0, \
                        f"{name}: unreadable image {image.shape}{context}"
                else:
                    assert re.search(rf"{re.escape(name)}.*skip|skip.*{re.escape(name)}",
                                     result.output, re.I), \
                        f"{name} neither written nor skipped with a reason{context}"


@pytest.mark.slow
@settings(max_examples=200, **COMMON)
@given(data=scenarios())
@example(data=STRAIGHT_LINE)
@example(data=ONE_SECOND)
@example(data=DIVERGING)
@example(data=LONG_RUN)
@example(data=LARGEST)
def test_run_ends_honestly(data: dict[str, Any]) -> None:
    check_run(data, figures=False)


@pytest.mark.slow
@settings(max_examples=25, **COMMON)
@given(data=scenarios(max_steps=FIGURE_MAX_STEPS))
@example(data=TEN_SECONDS)
@example(data=STRAIGHT_LINE)
@example(data=ONE_SECOND)
@example(data=DIVERGING)
@example(data=TEX_NAME)
def test_run_with_figures_writes_readable_pngs(data: dict[str, Any]) -> None:
    check_run(data, figures=True)


def test_straight_line_warns_about_assumption_1(tmp_path: Path) -> None:
    """``omega_r = 0`` violates Assumption 1 (``E_y`` is not controlled): never a bare ``ok``."""
    result, _ = run_cli(STRAIGHT_LINE, tmp_path / "out", figures=False)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    assert result.exit_code in (0, 2, 3), result.output
    assert warns_about_assumption1(result.output, "scenario"), \
        f"no warning about Assumption 1 for omega_r = 0:\n{result.output}"


def test_strict_json_parser_refuses_non_standard_tokens() -> None:
    assert parse_strict_json('{"a": 1.5}') == {"a": 1.5}
    for token in ("NaN", "Infinity", "-Infinity"):
        try:
            parse_strict_json(f'{{"a": {token}}}')
        except ValueError:
            continue
        raise AssertionError(f"{token} accepted")
    assert math.isnan(json.loads('{"a": NaN}')["a"])  # what the standard library alone accepts
