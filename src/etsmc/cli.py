"""Command-line interface: parses, builds configurations and calls the library; nothing more.

Exit status: 0 success (a ``degraded`` run too, with a warning line); 2 bad input or usage (one
line naming file, key and allowed values), or a violated condition under
``simulation.on_violation = "error"``; 3 a run diverged or its controller became singular (what
it computed up to then is still written); 4 ``etsmc check --strict`` found a violated condition;
130 interrupted; 1 an internal error (a bug; ``ETSMC_DEBUG=1`` shows its traceback).

What a command says besides its result (:class:`Output`): each distinct warning once, at the
end of the command, the violated conditions of the theory checks as one summary line;
``--quiet`` / ``-q`` only errors, ``--verbose`` every violated condition too. A refusal for bad
input is its one line alone.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
import warnings
from importlib import resources
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

from etsmc import __version__
from etsmc.components import ComponentError
from etsmc.config import ScenarioError, load_scenario, shipped_scenarios
from etsmc.verbosity import (
    COMPILE_NOTICE,
    NORMAL,
    QUIET,
    VERBOSE,
    Output,
    Quiet,
    Verbose,
    compile_notice,
    with_verbosity,
)

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_VIOLATED = 4
EXIT_INTERNAL = 1
EXIT_INTERRUPTED = 130


try:  # typer >= 0.2x carries its own copy of click
    from typer._click import exceptions as _click
    from typer._click.globals import get_current_context
except ImportError:  # pragma: no cover - older typer on the installed click
    from click import exceptions as _click
    from click import get_current_context

_NO_ARGS = getattr(_click, "NoArgsIsHelpError", ())
_ABORT = tuple(x for x in (getattr(_click, "Abort", None), typer.Abort, KeyboardInterrupt) if x)


def _interrupted(exc: BaseException) -> bool:
    """``exc`` is, or was raised while handling, a Ctrl-C (a compiled kernel interrupted by one
    returns a ``SystemError`` chained to the ``KeyboardInterrupt``)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


class _OneLineErrors(TyperGroup):
    """Usage errors (unknown option, missing argument, bad value) as one line, exit 2."""

    def invoke(self, ctx):
        """A Ctrl-C in a command as an abort (which :meth:`main` reports), not as typer's silent
        exit 130. Python's warnings go to :data:`_out` (every theory check's, to be counted),
        said at the end of the command."""
        from etsmc.checks import CheckWarning

        with warnings.catch_warnings(), compile_notice(_compiling):
            warnings.simplefilter("always", CheckWarning)
            warnings.showwarning = _out.python_warning
            try:
                return super().invoke(ctx)
            except (typer.Exit, _click.ClickException):  # a command's own ending (it said why)
                raise
            except Exception as exc:
                if _interrupted(exc):
                    raise typer.Abort() from exc
                raise
            except KeyboardInterrupt as exc:
                raise typer.Abort() from exc
            finally:
                _out.flush()

    def get_command(self, ctx, name):
        """The command ``name``; ``study``'s help names every study (read from its registry only
        when a help text is shown or the command runs)."""
        cmd = super().get_command(ctx, name)
        if name == "study" and cmd is not None:
            from etsmc.experiments.studies import STUDIES

            names = ", ".join(STUDIES)
            cmd.short_help = f"Run a study beyond the article: {names}."
            if "NAME is one of" not in (cmd.help or ""):
                cmd.help = f"{cmd.help}\n\nNAME is one of: {names}."
        return cmd

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        global _out
        _out = Output()
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except _NO_ARGS as exc:  # "etsmc" alone: the help text, as with --help
            typer.echo(exc.ctx.get_help())
            rv = 0
        except _click.UsageError as exc:
            where = f"{exc.ctx.command_path}: " if exc.ctx is not None else ""
            hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx is not None else ""
            typer.echo(f"etsmc: error: {where}{exc.format_message()}{hint}", err=True)
            rv = EXIT_BAD_INPUT
        except _click.ClickException as exc:
            typer.echo(f"etsmc: error: {exc.format_message()}", err=True)
            rv = exc.exit_code
        except _ABORT:
            typer.echo("etsmc: interrupted", err=True)
            rv = EXIT_INTERRUPTED
        except ComponentError as exc:  # a user's component that breaks its contract
            typer.echo(f"etsmc: error: {' '.join(str(exc).split())}", err=True)
            rv = EXIT_BAD_INPUT
        except Exception as exc:  # a bug: one line, the traceback on request
            if os.environ.get("ETSMC_DEBUG"):
                raise
            msg = " ".join(str(exc).split())
            typer.echo(f"etsmc: internal error: {type(exc).__name__}: {msg} (a bug in etsmc: "
                       "ETSMC_DEBUG=1 shows the traceback; please report it)", err=True)
            rv = EXIT_INTERNAL
        if standalone_mode:
            sys.exit(rv if isinstance(rv, int) else 0)
        return rv


app = typer.Typer(cls=_OneLineErrors, add_completion=False, no_args_is_help=True,
                  pretty_exceptions_enable=False, rich_markup_mode=None,
                  help="etsmc: event-triggered sliding-mode control of differential-drive robots.")


def shipped_path(name: str):
    """Context manager: the path of the shipped scenario file ``name``."""
    return resources.as_file(resources.files("etsmc") / "scenarios" / f"{name}.toml")


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    """End the command with ``etsmc: error: MESSAGE`` and exit status ``code``: a refusal for bad
    input (2) alone, any other after the warnings collected so far."""
    if code == EXIT_BAD_INPUT:
        _out.drop()
    else:
        _out.flush()
    typer.echo(f"etsmc: error: {message}", err=True)
    raise typer.Exit(code)


def warn(message: str) -> None:
    """A warning line, said once at the end of the command (:class:`Output`)."""
    _out.warn(message)


def info(message: str) -> None:
    """A progress line on standard output, except under ``--quiet``."""
    if _out.level > QUIET:
        typer.echo(message)


_out = Output()
"""The current command's :class:`Output` (a new one per command line)."""


def note(message: str) -> None:
    """A line on standard error said now (not a warning: nothing is wrong), except under
    ``--quiet``."""
    if _out.level > QUIET:
        typer.echo(message, err=True)


def _compiling() -> None:
    """The line before a cold compile of the engine (issue 19), except under ``--quiet``."""
    if _out.level > QUIET:
        typer.echo(COMPILE_NOTICE, err=True)


def _set_level(quiet: bool, verbose: bool) -> None:
    """The level of ``--quiet`` / ``--verbose``, given before the command's name (``etsmc -q
    run``), after it (``etsmc run -q``) or both; the two together exit 2."""
    quiet = quiet or _out.level == QUIET
    verbose = verbose or _out.level == VERBOSE
    if quiet and verbose:
        fail("--quiet and --verbose exclude each other")
    _out.level = QUIET if quiet else VERBOSE if verbose else NORMAL


def _version(value: bool) -> None:
    if value:
        typer.echo(f"etsmc {__version__}")
        raise typer.Exit()


@app.callback(epilog="--quiet / -q and --verbose go before or after the command's name "
                     "('etsmc -q run ...' or 'etsmc run ... -q'); 'etsmc COMMAND --help' lists "
                     "each command's own options.")
def _main(version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                                help="Print the version and exit.")] = False,
          quiet: Quiet = False, verbose: Verbose = False) -> None:
    """etsmc: event-triggered sliding-mode control of differential-drive robots."""
    _set_level(quiet, verbose)


def _load(scenario: str):
    _out.source = scenario
    from etsmc.references import ReferenceWarning

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ReferenceWarning)
            sc = load_scenario(scenario)
    except ScenarioError as exc:
        fail(str(exc))
    for text in dict.fromkeys(str(w.message) for w in caught
                              if issubclass(w.category, ReferenceWarning)):
        warn(f"{scenario}: {text}")
    for w in caught:  # any other warning as Python would have shown it
        if not issubclass(w.category, ReferenceWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return sc


def _open_model(sc, scenario: str):
    """The MuJoCo model of a ``[plant] kind = "mujoco"`` scenario, loaded and checked against the
    actuator's geometry as ``etsmc run`` does (None for a compiled plant); exit 2 with its line."""
    if sc.plant.kind != "mujoco":
        return None
    from etsmc.plants.mujoco import MujocoPlant, PlantError
    from etsmc.simulate import check_geometry

    try:
        plant = MujocoPlant.from_spec(sc.plant, sc.simulation.dt)
        check_geometry(sc, plant)
    except PlantError as exc:
        fail(f"{scenario}: plant: {exc}")
    return plant


def _command_line() -> str:
    import shlex

    return " ".join(["etsmc", *map(shlex.quote, sys.argv[1:])])


def _lock(out: Path) -> None:
    """Hold the lock of the output folder ``out`` (:mod:`etsmc.lock`) until the command ends
    (also on an error or a Ctrl-C); exit 2 in one line while another live command holds it."""
    from etsmc.lock import FolderLocked, locked

    try:
        get_current_context().with_resource(locked(out, _command_line(), warn=warn))
    except FolderLocked as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{out}: cannot create its lock file ({exc.strerror or exc})")


def _guard(sc):
    """The theory checks before a run: one summary warning at the end of the command
    (:class:`Output`), exit 2 under on_violation = error."""
    from etsmc.checks import CheckError, guard

    start, end = sc.metrics.steady_start, sc.simulation.n_steps * sc.simulation.dt
    if start > end + 1e-12:
        warn(f"{sc.name}: metrics.steady_start = {start:g} s is after the end of the run "
             f"({end:g} s): the steady-state errors (MAX, a Monte Carlo run's position error "
             "and so its success) are undefined; set metrics.steady_start below the duration")
    try:
        return guard(sc)
    except CheckError as exc:
        fail(str(exc))


@app.command()
def check(scenario: Annotated[str, typer.Argument(help="Scenario file (.toml) or shipped name.")],
          json_out: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")]
          = False,
          strict: Annotated[bool, typer.Option("--strict", help="Exit 4 when a condition is "
                                               "violated.")] = False) -> None:
    """Evaluate every condition the article states for SCENARIO from a priori bounds (no
    simulation): condition | equation | required | actual | holds. Loads what 'etsmc run'
    loads (data files, the MuJoCo model) and refuses what it refuses. Exit 0 with violated
    conditions (the article's own gains violate some), 4 with --strict, 2 for bad input."""
    from etsmc.checks import check as run_check
    from etsmc.result import dumps_json

    sc = _load(scenario)
    _open_model(sc, scenario)
    report = run_check(sc)
    typer.echo(dumps_json(report.to_dict()) if json_out else report.to_text())
    if report.violated and strict:
        raise typer.Exit(EXIT_VIOLATED)


@app.command()
def run(scenario: Annotated[str, typer.Argument(help="Scenario file (.toml) or shipped name.")],
        out: Annotated[Path | None, typer.Option("--out", "-o", help="Output directory (default: "
                                                 "runs/NAME, NAME the scenario's name made safe "
                                                 "for a path; never the folder of 'etsmc "
                                                 "reproduce').")] = None,
        figures: Annotated[bool, typer.Option(help="Write figures.")] = True,
        fmt: Annotated[str, typer.Option("--format", help=FORMAT_HELP)] = "png",
        dpi: Annotated[float | None, typer.Option(help=DPI_HELP)] = None,
        titles: Annotated[bool, typer.Option("--titles", help=TITLES_HELP)] = False,
        width: Annotated[str, typer.Option(help=WIDTH_HELP)] = "auto") -> None:
    """Simulate one scenario; write result.npz/.json, result_events.csv, metrics.json,
    figures and an index (index.html, README.md) to OUT. The theory checks run first (see
    'etsmc check')."""
    from etsmc.lock import LOCK_FILE
    from etsmc.metrics import metrics_json
    from etsmc.plants.mujoco import PlantError
    from etsmc.result import replace_outputs, write_json_atomic
    from etsmc.simulate import attach_diagnostics, simulate

    sc = _load(scenario)
    out = Path("runs") / path_name(sc.name) if out is None else out
    formats = _formats(fmt, dpi, width)
    _probe_output(out)
    _open_model(sc, scenario)  # a refused model writes nothing
    report = _guard(sc)  # before the output folder exists: a refused run writes nothing
    _same_kind(out, "run")
    created = _check_writable(out)
    _lock(out)
    _out.recorded.append(out / "metrics.json")
    t0 = time.perf_counter()
    try:
        res = simulate(sc, checks=False)
    except PlantError as exc:
        if created and all(p.name == LOCK_FILE for p in out.iterdir()):
            (out / LOCK_FILE).unlink()
            out.rmdir()
        fail(f"{scenario}: plant: {exc}")
    attach_diagnostics(sc, res, report)
    elapsed = time.perf_counter() - t0
    metrics = metrics_json(res, sc.metrics)
    ev = metrics["transmissions"]
    ev["continuous"] = len(res.t)
    metrics["status"] = res.status
    metrics["diagnostics"] = res.diagnostics
    # a folder of an older etsmc (no record of its files) that holds a run: its fixed names go
    legacy = _run_files() if any((out / f).exists() for f in FOLDER_KINDS["run"]) else ()
    try:
        written = [*res.save(out, events=True), out / "result_events.csv",
                   write_json_atomic(out / "metrics.json", metrics)]
        with _plot_options(formats, dpi, titles, width):
            drawn, skipped = _figures(sc, res, out, formats, dpi) if figures else ([], [])
        # the folder holds this run alone: the previous run's files (its figures in every
        # format, exports, animations) go; files etsmc did not write stay, listed apart
        replace_outputs(out, [*written, *drawn], legacy)
        _index(out)
    except OSError as exc:
        fail(f"{out}: cannot write the results ({exc.strerror or exc})")
    typer.echo(f"{sc.name}: {res.status}, {len(res.t) - 1} steps in {elapsed:.2f} s -> {out}")
    for name in ("E_x", "E_y", "E_theta"):
        m = metrics[name]
        settle = (f"{m['settling_time']:.3g} s" if m.get("settled", m["settling_time"] is not None)
                  else "none (never within the band)")
        typer.echo(f"  {name:8s} IAE {_num(m['iae'], '.4g')}  MAX {_num(m['max'], '.3g')}  "
                   f"settling {settle}")
    act = metrics["actuator"]
    if act["saturated_time"] > 0.0:
        typer.echo(f"  energy   {_num(metrics['energy'], '.4g')} commanded, "
                   f"{_num(metrics['energy_applied'], '.4g')} applied")
        typer.echo(f"  actuator applied command differed from the commanded one for "
                   f"{act['saturated_time']:.3g} s ({100 * act['saturated_fraction']:.1f} % of "
                   f"the run); peak |v| commanded {_num(act['peak_commanded']['v'], '.3g')}, "
                   f"applied {_num(act['peak_applied']['v'], '.3g')} m/s")
    else:
        typer.echo(f"  energy   {_num(metrics['energy'], '.4g')}")
    gaps = ev["inter_event"]
    typer.echo(f"  events   {ev['events']} of {len(res.t)} samples, lost {ev['lost']}; inter-event "
               f"min {_num(gaps['min'], '.3g')} s, mean {_num(gaps['mean'], '.3g')} s, "
               f"max {_num(gaps['max'], '.3g')} s")
    for reason in skipped:
        warn(reason)
    for d in res.diagnostics.get("run", []):
        if not d["degrades"]:
            warn(f"{sc.name}: {d['message']}")
    if res.status == "degraded":
        warn(f"{sc.name}: run degraded: {res.message}")
    elif not res.ok:
        fail(f"{sc.name}: run {res.status}: {res.message}; partial result written to {out}",
             EXIT_DIVERGED)


def path_name(name: str) -> str:
    """``name`` (a scenario's) as one safe path component: letters, digits, ``.``, ``_``, ``-``
    kept, every other run of characters one ``_``, at most 100 characters; never empty, never
    starting with a dot."""
    import re

    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_").lstrip(".")[:100]
    return safe or "scenario"


def _num(x, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def _figures(sc, res, out: Path, formats: tuple[str, ...] = ("png",),
             dpi: float | None = None) -> tuple[list[Path], list[str]]:
    """The run's figures (:func:`etsmc.plots.save_all`): the files written, and the reasons of
    those skipped."""
    from etsmc import plots

    written = plots.save_all({sc.controller.name: res}, out, sc.name, formats=formats, dpi=dpi)
    return ([path for path, reason in written if not reason],
            [f"figure {path.name} skipped: {reason}" for path, reason in written if reason])


@app.command()
def reproduce(experiments: Annotated[list[str] | None, typer.Argument(
                  help="Experiments to run (default: all of exp1, exp2).")] = None,
              out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path("out"),
              fmt: Annotated[str, typer.Option("--format", help=FORMAT_HELP)] = "png",
              dpi: Annotated[float | None, typer.Option(help=DPI_HELP)] = None,
              titles: Annotated[bool, typer.Option("--titles", help=TITLES_HELP)] = False,
              width: Annotated[str, typer.Option(help=WIDTH_HELP)] = "auto") -> None:
    """Reproduce the article's experiments: metrics.json, tables and figures under OUT/<exp>/;
    the theory checks of every run go to OUT/<exp>/diagnostics.json."""
    from etsmc.experiments import EXPERIMENTS

    names = experiments or list(EXPERIMENTS)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        fail(f"unknown experiment {unknown[0]!r}; allowed: {', '.join(EXPERIMENTS)}")
    formats = _formats(fmt, dpi, width)
    _check_writable(out)
    _lock(out)
    for name in names:
        t0 = time.perf_counter()
        module = __import__(f"etsmc.experiments.{name}", fromlist=["reproduce"])
        seen = len(_out.reports)
        with _plot_options(formats, dpi, titles, width):
            module.reproduce(out, log=info)
        _record_violations(out / name / "diagnostics.json", seen)
        typer.echo(f"{name}: done in {time.perf_counter() - t0:.1f} s")
    _index(out)


def _record_violations(path: Path, since: int) -> None:
    """Write every distinct violated condition of the runs since the ``since``-th report to
    ``path`` (``{"violated": [line, ...]}``), which the summary line then names."""
    from etsmc.result import write_json_atomic

    lines = sorted({f"{rep.scenario}: {r.warning()}" for rep in _out.reports[since:]
                    for r in rep.violated})
    write_json_atomic(path, {"violated": lines})
    if lines:
        _out.recorded.append(path)


@app.command()
def montecarlo(scenario: Annotated[str, typer.Argument(help="Scenario with a [montecarlo] section.")],
               runs: Annotated[int, typer.Option("--runs", "-n", min=1,
                                                 help="Number of runs.")] = 1000,
               seed: Annotated[int, typer.Option("--seed", "-s", min=0,
                                                 help="Seed of the study.")] = 0,
               out: Annotated[Path, typer.Option("--out", "-o")] = Path("out/montecarlo"),
               workers: Annotated[int | None, typer.Option(min=1, help="Local worker processes "
                                                           "(default: all cores).")] = None,
               scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address "
                                                             "(tcp://host:port).")] = None,
               resume: Annotated[bool, typer.Option("--resume", help="Finish an interrupted "
                                                    "study in OUT.")] = False,
               chunk_size: Annotated[int, typer.Option(min=1, help="Runs per chunk (the unit "
                                                       "of work and of saving).")] = 250,
               progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True) -> None:
    """Monte Carlo study: RUNS runs of SCENARIO with the inputs its [montecarlo] section varies.
    The theory checks of the nominal scenario run first."""
    from etsmc.montecarlo import (
        MonteCarloError,
        MonteCarloInterrupted,
        check_variations,
        run_montecarlo,
    )

    sc = _load(scenario)
    try:
        check_variations(sc, scenario)  # a study that cannot start, before the theory checks
    except MonteCarloError as exc:
        fail(str(exc))
    _probe_output(out)
    _guard(sc)
    _same_kind(out, "montecarlo")
    _check_writable(out)
    _lock(out)  # --resume too: one command writes a study at a time
    t0 = time.perf_counter()
    try:
        summary = run_montecarlo(sc, runs, seed, out, workers=workers, scheduler=scheduler,
                                 resume=resume, chunk_size=chunk_size,
                                 progress=progress and _out.level > QUIET, log=info,
                                 source=scenario, note=note)
    except MonteCarloInterrupted as exc:
        fail(str(exc), EXIT_INTERRUPTED)
    except MonteCarloError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{out}: cannot write the study ({exc.strerror or exc})")
    typer.echo(f"{sc.name}: {summary['runs']} runs in {time.perf_counter() - t0:.1f} s -> {out}")
    typer.echo(f"  success rate {100 * summary['success_rate']:.2f} % ({summary['criterion']})")
    from etsmc.export import tables_to_parquet

    try:
        tables_to_parquet(out)  # runs.parquet beside runs.csv, where pyarrow is installed
        _index(out)
    except OSError as exc:
        fail(f"{out}: cannot write the study's index ({exc.strerror or exc})")


@app.command()
def bench(suite: Annotated[str, typer.Option("--suite", help="Tier of the suite: quick, full "
                                             "or mujoco (needs the mujoco extra).")] = "quick",
          controller: Annotated[list[str] | None, typer.Option(
              "--controller", "-c", help="An entry of the suite, a registered controller kind "
              "(a plug-in's too), module:Class (a controller component) or module:callable (a "
              "Gymnasium policy of etsmc/Tracking-v0); repeat for several (default: every "
              "entry).")
          ] = None,
          out: Annotated[Path, typer.Option("--out", "-o")] = Path("out/bench"),
          version: Annotated[str, typer.Option("--suite-version", help="Version of the suite "
                                               "(shipped: v1).")] = "v1",
          resume: Annotated[bool, typer.Option("--resume", help="Finish an interrupted "
                                               "benchmark in OUT.")] = False,
          export: Annotated[Path | None, typer.Option("--export", help="Write the tasks as "
                                                      "scenario files into this folder and "
                                                      "stop.")] = None,
          workers: Annotated[int, typer.Option(min=1, help="Local worker processes (default "
                                               "1: this process).")] = 1,
          scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address "
                                                        "(tcp://host:port): score the (entry, "
                                                        "task) pairs on that cluster.")] = None,
          progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True) -> None:
    """Score controllers on the versioned benchmark suite (docs/bench.md): every entry on the
    same tasks, poses and noise draws; writes leaderboard.md, leaderboard.csv, figures and the
    index into OUT."""
    from etsmc.bench import BenchError, load_suite
    from etsmc.bench.export import export_tasks
    from etsmc.bench.leaderboard import Leaderboard
    from etsmc.bench.runner import BenchInterrupted, select_entries
    from etsmc.bench.runner import run as run_bench

    try:
        st = load_suite(version)
        if suite not in st.tiers:
            fail(f"--suite {suite!r}: not a tier of {st.tag} (tiers: {', '.join(st.tiers)})")
        entries, imported = select_entries(st, controller, warn)
        if export is not None:
            _probe_output(export)
            written = export_tasks(st, suite, entries, export)
            typer.echo(f"{st.tag}, tier {suite}: {len(written)} scenario files -> {export}")
            return
        _probe_output(out)
        _same_kind(out, "bench")
        _check_writable(out)
        _lock(out)
        t0 = time.perf_counter()
        records = run_bench(st, suite, entries, out, imported=imported, resume=resume,
                            progress=progress and _out.level > QUIET, workers=workers,
                            scheduler=scheduler, log=info)
        board = Leaderboard(records, {k: e.label for k, e in entries.items()}, st.tag, suite,
                            frozenset(k for k, e in entries.items() if e.event_triggered))
        board.write(out)
        _index(out)
    except BenchInterrupted as exc:
        fail(str(exc), EXIT_INTERRUPTED)
    except BenchError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{out}: cannot write the benchmark ({exc.strerror or exc})")
    typer.echo(f"{st.tag}, tier {suite}: {len(board.entries)} entries x {len(board.tasks)} "
               f"tasks in {time.perf_counter() - t0:.1f} s -> {out}")
    typer.echo(board.summary_markdown(), nl=False)


@app.command()
def scenarios(copy: Annotated[tuple[str, Path] | None, typer.Option(
                  "--copy", metavar="NAME DEST",
                  help="Copy shipped scenario NAME to DEST (a file or a folder) to start your "
                       "own.")] = None) -> None:
    """List the scenarios shipped with etsmc, with their files; --copy NAME DEST starts one of
    your own from a shipped one."""
    if copy is not None:
        name, dest = copy
        if name not in shipped_scenarios():
            fail(f"no shipped scenario {name!r}; shipped: {', '.join(shipped_scenarios())}")
        target = dest / f"{name}.toml" if dest.is_dir() else dest
        if not target.parent.is_dir():
            fail(f"{target}: no such directory {target.parent}")
        from etsmc.result import write_text_atomic

        with shipped_path(name) as src:
            # the data files it names (a recorded path), at the same place beside the copy
            data = [(Path(f), target.parent / Path(f).relative_to(src.parent))
                    for f in load_scenario(name).reference.data_files()]
            for path in (target, *(to for _, to in data)):
                if path.exists():
                    fail(f"{path}: already exists (not overwritten)")
            text = renamed(src.read_text(encoding="utf-8"), target.stem, name)
            try:
                write_text_atomic(target, text)
                for f, to in data:
                    to.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(f, to)
            except OSError as exc:
                fail(f"{target}: cannot write ({exc.strerror or exc})")
        typer.echo(f"{name} -> {target} (name = {target.stem!r})"
                   + "".join(f", {to}" for _, to in data))
        return
    for name in shipped_scenarios():
        with shipped_path(name) as path:
            typer.echo(f"{name:20s} {load_scenario(name).description}\n{'':20s} {path}")


def renamed(text: str, name: str, origin: str) -> str:
    """The TOML scenario ``text`` with its top-level ``name`` set to ``name`` (that line replaced,
    or one added before the first table) and a first comment line saying it was copied from the
    shipped scenario ``origin``: figures and messages then label the copy with its own name."""
    import json
    import re

    line = f"name = {json.dumps(name)}"  # a JSON string is a TOML basic string
    table = re.search(r"(?m)^[ \t]*\[", text)
    head, rest = (text[:table.start()], text[table.start():]) if table else (text, "")
    key = re.compile(r"(?m)^[ \t]*name[ \t]*=.*$")
    if key.search(head):
        head = key.sub(lambda _: line, head, count=1)
    else:
        head += ("" if not head or head.endswith("\n") else "\n") + line + "\n\n"
    return f"# copied from etsmc's shipped scenario {origin!r} and renamed {name!r}\n{head}{rest}"


@app.command()
def schema(out: Annotated[Path | None, typer.Option("--out", "-o", help="Write to this file "
                                                    "instead of standard output.")] = None) -> None:
    """The JSON Schema of scenario files (for editors and validators)."""
    import json

    from etsmc.config import Scenario
    from etsmc.result import write_text_atomic

    text = json.dumps(Scenario.model_json_schema(), indent=2) + "\n"
    if out is None:
        typer.echo(text, nl=False)
        return
    if not out.parent.is_dir():
        fail(f"{out}: no such directory {out.parent}")
    try:
        write_text_atomic(out, text)
    except OSError as exc:
        fail(f"{out}: cannot write ({exc.strerror or exc})")
    typer.echo(f"scenario schema -> {out}")


@app.command()
def study(name: Annotated[str, typer.Argument(help="Study to run (listed above).",
                                              metavar="NAME")],
          out: Annotated[Path, typer.Option("--out", "-o")] = Path("out")) -> None:
    """Run a study beyond the article: its Markdown report REPORT.md goes to OUT/studies/, the
    violated conditions of its runs beside it, to REPORT.diagnostics.json."""
    from etsmc.experiments import studies

    if name not in studies.STUDIES:
        fail(f"unknown study {name!r}; allowed: {', '.join(studies.STUDIES)}")
    _check_writable(out)
    _lock(out)
    seen = len(_out.reports)
    path = Path(studies.STUDIES[name](out, log=info))
    _record_violations(path.with_name(f"{path.stem}.diagnostics.json"), seen)
    _index(path.parent)  # the study's own folder (OUT may be a documentation folder)
    typer.echo(f"{name}: wrote {path}")


@app.command()
def tune(scenario: Annotated[str | None, typer.Argument(
             help="Scenario with a [tune] section (file or shipped tuning scenario).")] = None,
         trials: Annotated[int | None, typer.Option("--trials", "-n", min=1, help="Finished "
                                                    "trials the study holds at the end "
                                                    "(default: [tune] trials).")] = None,
         out: Annotated[Path, typer.Option("--out", "-o")] = Path("out/tune"),
         resume: Annotated[bool, typer.Option("--resume", help="Continue (or join) the study in "
                                              "OUT / --storage.")] = False,
         workers: Annotated[int, typer.Option(min=1, help="Local worker processes.")] = 1,
         storage: Annotated[str | None, typer.Option(help="optuna storage URL (default: "
                                                     "sqlite in OUT/study.db).")] = None,
         scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address "
                                                       "(tcp://host:port).")] = None,
         show_dir: Annotated[Path | None, typer.Option("--show", help="Reprint the front of the "
                                                       "study in this folder.")] = None,
         progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True) -> None:
    """Tune SCENARIO's gains with optuna (NSGA-II): the Pareto front of its [tune] objectives
    under its constraints, every trial in OUT/trials.csv, the front in OUT/front.md and
    front.png, a scenario file per chosen point in OUT/points/. Exit 4 if no trial is feasible."""
    from etsmc.tuning import EXIT_INFEASIBLE, TuneError, require_optuna, run_tune, show

    try:
        if show_dir is not None:
            res = show(show_dir)
            typer.echo(f"{res['name']}: {res['complete']} complete trials, {res['feasible']} "
                       f"feasible, {len(res['front'])} on the front\n{res['table']}", nl=False)
            return
        if scenario is None:
            fail("tune: give a SCENARIO, or --show DIR")
        require_optuna()  # before the folder exists: a refused study writes nothing
        _same_kind(out, "tune")
        _tune_lock(out, resume)
        t0 = time.perf_counter()
        res = run_tune(scenario, trials, out, resume=resume, workers=workers, storage=storage,
                       scheduler=scheduler, log=info, warn=warn,
                       progress=progress and _out.level > QUIET, note=note)
    except TuneError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{out}: cannot write the study ({exc.strerror or exc})")
    try:
        _index(out)
    except OSError as exc:
        fail(f"{out}: cannot write the study's index ({exc.strerror or exc})")
    typer.echo(f"{res['complete']} complete trials, {res['feasible']} feasible, "
               f"{len(res['front'])} on the front in {time.perf_counter() - t0:.1f} s -> {out}")
    if not res["front"]:
        near = "; ".join(f"trial {r['number']} (total violation {r['violation']:.3g}: "
                         + ", ".join(k.removeprefix("margin:") for k, v in r.items()
                                     if k.startswith("margin:") and v > 0) + ")"
                         for r in res["closest"])
        fail(f"no trial meets every constraint; closest: {near or 'none finished'}",
             EXIT_INFEASIBLE)
    typer.echo(res["table"], nl=False)
    typer.echo(f"scenario files of {len(res['files'])} front points in {out / 'points'}")


def _tune_lock(out: Path, resume: bool) -> None:
    """A new study holds its folder's lock as every command does; ``--resume`` joins a study
    that another ``etsmc tune`` process is running in the same folder (documented), but never a
    folder that another command holds."""
    from etsmc.lock import describe, live_holder

    if not resume:
        _check_writable(out)
        _lock(out)
        return
    holder = live_holder(out) if out.is_dir() else None
    if holder is not None and not str(holder.get("command", "")).startswith("etsmc tune"):
        fail(f"{out}: locked by another etsmc command ({describe(holder)}); wait for it or "
             f"choose another --out")


FORMAT_HELP = "Figure formats, comma-separated: png, pdf, svg."
DPI_HELP = "Resolution of PNG figures (default 150)."
TITLES_HELP = "Draw each figure's title above it (by default only in the file's metadata)."
WIDTH_HELP = ("Figure width: auto (each figure its own journal width), single (3.5 in) or "
              "double (7 in).")


def _formats(fmt: str, dpi: float | None, width: str = "auto") -> tuple[str, ...]:
    """``--format``, ``--dpi`` and ``--width`` checked (exit 2 with the allowed values)."""
    from etsmc import plots

    try:
        if dpi is not None:
            plots.check_dpi(dpi)
        plots.check_width(width)
        return plots.parse_formats(fmt)
    except ValueError as exc:
        fail(f"--format/--dpi/--width: {exc}")


def _plot_options(formats: tuple[str, ...], dpi: float | None, titles: bool = False,
                  width: str = "auto"):
    from etsmc import plots

    return plots.output_options(formats=formats, dpi=dpi, titles=titles, width=width)


def _index(out: Path) -> None:
    """index.html and README.md of OUT (:func:`etsmc.index.write_index`)."""
    from etsmc.index import write_index

    write_index(out, command=_command_line())


@app.command()
def animate(result_dir: Annotated[Path, typer.Argument(help="Folder of a run (etsmc run's OUT).")],
            out: Annotated[Path, typer.Option("--out", "-o", help="Output file: .gif or "
                                              ".mp4.")] = Path("robot.gif"),
            speed: Annotated[float, typer.Option(help="Speed-up over real time (1: real "
                                                 "time).")] = 4.0,
            fps: Annotated[float, typer.Option(help="Frames per second of the file.")] = 15.0,
            stem: Annotated[str, typer.Option(help="Run to animate: STEM.npz in "
                                              "RESULT_DIR.")] = "result",
            dpi: Annotated[float, typer.Option(help="Pixels per inch of the frames (100: 1280 x "
                                               "720).")] = 100.0
            ) -> None:
    """Animate a saved run: the robot, its reference, the trail, the events on the link, the
    error and the command. GIF through Pillow, MP4 through ffmpeg (or imageio-ffmpeg)."""
    from etsmc.animate import AnimateError
    from etsmc.animate import animate as make_animation
    from etsmc.result import record_outputs

    t0 = time.perf_counter()
    res = _load_result(result_dir, stem)
    try:
        info = make_animation(res, out, speed=speed, fps=fps, dpi=dpi,
                              title=f"{result_dir.name}/{stem}, x{speed:g}")
        if out.parent.resolve() == result_dir.resolve():  # the run's own: a new run replaces it
            record_outputs(result_dir, [out])
    except AnimateError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{out}: cannot write ({exc.strerror or exc})")
    typer.echo(f"{out}: {info['frames']} frames at {fps:g} fps (x{speed:g} real time) with "
               f"{info['writer']} in {time.perf_counter() - t0:.1f} s")


def _load_result(directory: Path, stem: str):
    """The run ``STEM`` of ``directory``, validated (:func:`etsmc.result.load_result`); exit 2
    with its one line otherwise."""
    from etsmc.result import ResultError, load_result

    if not (directory / f"{stem}.npz").exists() and not (directory / f"{stem}.json").exists():
        fail(f"{directory}: no saved run {stem}.npz + {stem}.json (write one with 'etsmc run "
             "SCENARIO --out DIR')")
    try:
        return load_result(directory, stem)
    except ResultError as exc:
        fail(str(exc))


@app.command()
def export(result_dir: Annotated[Path, typer.Argument(help="Output folder of etsmc run, "
                                                      "reproduce or montecarlo.")],
           fmt: Annotated[str, typer.Option("--format", help="csv or parquet.")] = "csv",
           out: Annotated[Path | None, typer.Option("--out", "-o", help="Folder to write into "
                                                    "(default: beside each run).")] = None
           ) -> None:
    """Write the runs of RESULT_DIR (and its results/ folder) as CSV or Parquet tables with
    units in the column names; with parquet, also a Parquet twin of every CSV table."""
    from etsmc.export import ExportError, export_results
    from etsmc.result import ResultError

    try:
        written = export_results(result_dir, fmt, out)
    except (ExportError, ResultError) as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{out or result_dir}: cannot write ({exc.strerror or exc})")
    for path in written:
        typer.echo(f"-> {path}")


def _probe_output(out: Path) -> None:
    """Refuse an output folder that cannot be made, without making it: an existing non-folder,
    or a missing one whose nearest existing parent is not a writable folder."""
    if out.exists():
        if not out.is_dir():
            fail(f"{out}: not a directory")
        return
    parent = out.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        fail(f"{out}: cannot create output directory (Not a directory: {parent})")
    if not os.access(parent, os.W_OK | os.X_OK):
        fail(f"{out}: cannot create output directory ({parent} is not writable)")


FOLDER_KINDS = {"run": ("result.json", "result.npz"), "montecarlo": ("manifest.json", "runs.csv"),
                "tune": ("tune.json", "study.db", "trials.csv"), "bench": ("bench.json",)}
"""The files that say which command's results a folder holds (a folder holds one command's)."""


def _run_files() -> tuple[str, ...]:
    """The files ``etsmc run`` and ``etsmc export`` write into a run's folder under fixed names
    (those a folder of an etsmc without :data:`etsmc.result.OUTPUTS_FILE` may hold)."""
    from etsmc.export import FORMATS as TABLES
    from etsmc.plots import EVENT_FIGURES, FORMATS, RUN_FIGURES

    return (*FOLDER_KINDS["run"], "result_events.csv", "metrics.json",
            *(f"result.{fmt}" for fmt in TABLES),
            *(f"{stem}.{fmt}" for stem, _, _ in RUN_FIGURES + EVENT_FIGURES for fmt in FORMATS))


def _same_kind(out: Path, command: str) -> None:
    """Exit 2 in one line when ``out`` holds the results of another command than ``command``
    (a study's files mixed with a run's would make neither readable)."""
    for other, files in FOLDER_KINDS.items():
        found = next((f for f in files if (out / f).exists()), None) if other != command else None
        if found:
            fail(f"{out}: holds the results of etsmc {other} ({found}); give etsmc {command} "
                 f"another --out")


def _check_writable(out: Path) -> bool:
    """``out`` exists (created if needed) and a file can be written in it; True when it was
    created here."""
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        fail(f"{out}: not a directory")
    except OSError as exc:
        fail(f"{out}: cannot create output directory ({exc.strerror or exc})")
    if not out.is_dir():
        fail(f"{out}: not a directory")
    try:
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        fail(f"{out}: output directory not writable ({exc.strerror or exc})")
    return created


def _verbosity_everywhere() -> None:
    """Give every registered command ``--quiet`` / ``-q`` and ``--verbose``."""
    for command in app.registered_commands:
        command.callback = with_verbosity(command.callback, _set_level)


_verbosity_everywhere()


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    sys.exit(main())
