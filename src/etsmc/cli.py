"""Command-line interface: parses, builds configurations and calls the library; nothing more.

Exit status: 0 success; 2 bad input (one-line message naming file, key and allowed values);
3 a run diverged or its controller became singular (what it computed up to then is still
written).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from etsmc.config import ScenarioError, load_scenario, shipped_scenarios
from etsmc.experiments import EXPERIMENTS
from etsmc.result import write_text_atomic

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="etsmc: event-triggered sliding-mode control of differential-drive robots.")

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    typer.echo(f"etsmc: error: {message}", err=True)
    raise typer.Exit(code)


@app.command()
def run(scenario: Annotated[str, typer.Argument(help="Scenario file (.toml) or shipped name.")],
        out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path("out"),
        figures: Annotated[bool, typer.Option(help="Write PNG figures.")] = True) -> None:
    """Simulate one scenario; write result.npz/.json, metrics.json and figures to OUT."""
    from etsmc import plots
    from etsmc.metrics import event_metrics, tracking_metrics
    from etsmc.simulate import simulate

    try:
        sc = load_scenario(scenario)
    except ScenarioError as exc:
        fail(str(exc))
    _check_writable(out)
    t0 = time.perf_counter()
    res = simulate(sc)
    elapsed = time.perf_counter() - t0
    res.save(out)
    metrics = tracking_metrics(res, sc.metrics)
    ev = event_metrics(res)
    metrics["transmissions"] = {**ev, "continuous": len(res.t),
                                "event_times": res.t[res.event].tolist()}
    write_text_atomic(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    if figures:
        results = {sc.controller.name: res}
        plots.save(plots.figure_position(results, f"{sc.name}: robot position"), out / "position.png")
        plots.save(plots.figure_errors(results, f"{sc.name}: posture error"), out / "errors.png")
        plots.save(plots.figure_sliding(results, f"{sc.name}: sliding variable"), out / "sliding.png")
        plots.save(plots.figure_inputs(results, f"{sc.name}: control input"), out / "inputs.png")
        plots.save(plots.figure_estimation_error(results, f"{sc.name}: estimation error"),
                   out / "estimation.png")
    typer.echo(f"{sc.name}: {res.status}, {len(res.t) - 1} steps in {elapsed:.2f} s -> {out}")
    for name in ("E_x", "E_y", "E_theta"):
        m = metrics[name]
        typer.echo(f"  {name:8s} IAE {m['iae']:.4g}  MAX {m['max']:.3g}  "
                   f"settling {m['settling_time']:.3g} s")
    typer.echo(f"  energy   {metrics['energy']:.4g}")
    gaps = ev["inter_event"]
    typer.echo(f"  events   {ev['events']} of {len(res.t)} steps, lost {ev['lost']}; inter-event "
               f"min {gaps['min']:.3g} s, mean {gaps['mean']:.3g} s, max {gaps['max']:.3g} s")
    if not res.ok:
        fail(f"{sc.name}: run {res.status}: {res.message}; partial result written to {out}",
             EXIT_DIVERGED)


@app.command()
def reproduce(experiments: Annotated[list[str] | None, typer.Argument(
                  help=f"Experiments to run (default: all of {', '.join(EXPERIMENTS)}).")] = None,
              out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path("out")
              ) -> None:
    """Reproduce the article's experiments: metrics.json, tables and figures under OUT/<exp>/."""
    names = experiments or list(EXPERIMENTS)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        fail(f"unknown experiment {unknown[0]!r}; allowed: {', '.join(EXPERIMENTS)}")
    _check_writable(out)
    for name in names:
        t0 = time.perf_counter()
        module = __import__(f"etsmc.experiments.{name}", fromlist=["reproduce"])
        module.reproduce(out, log=typer.echo)
        typer.echo(f"{name}: done in {time.perf_counter() - t0:.1f} s")


@app.command()
def montecarlo(scenario: Annotated[str, typer.Argument(help="Scenario with a [montecarlo] section.")],
               runs: Annotated[int, typer.Option("--runs", "-n", help="Number of runs.")] = 1000,
               seed: Annotated[int, typer.Option("--seed", "-s", help="Seed of the study.")] = 0,
               out: Annotated[Path, typer.Option("--out", "-o")] = Path("out/montecarlo"),
               workers: Annotated[int | None, typer.Option(help="Local worker processes "
                                                           "(default: all cores).")] = None,
               scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address "
                                                             "(tcp://host:port).")] = None,
               resume: Annotated[bool, typer.Option("--resume", help="Finish an interrupted "
                                                    "study in OUT.")] = False,
               chunk_size: Annotated[int, typer.Option(help="Runs per chunk (the unit of "
                                                       "work and of saving).")] = 250,
               progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True) -> None:
    """Monte Carlo study: RUNS runs of SCENARIO with the inputs its [montecarlo] section varies."""
    from etsmc.montecarlo import MonteCarloError, run_montecarlo

    try:
        sc = load_scenario(scenario)
    except ScenarioError as exc:
        fail(str(exc))
    if chunk_size < 1:
        fail(f"--chunk-size must be >= 1, got {chunk_size}")
    if workers is not None and workers < 1:
        fail(f"--workers must be >= 1, got {workers}")
    _check_writable(out)
    t0 = time.perf_counter()
    try:
        summary = run_montecarlo(sc, runs, seed, out, workers=workers, scheduler=scheduler,
                                 resume=resume, chunk_size=chunk_size, progress=progress,
                                 log=typer.echo)
    except MonteCarloError as exc:
        fail(str(exc))
    typer.echo(f"{sc.name}: {summary['runs']} runs in {time.perf_counter() - t0:.1f} s -> {out}")
    typer.echo(f"  success rate {100 * summary['success_rate']:.2f} % ({summary['criterion']})")


@app.command()
def scenarios() -> None:
    """List the scenarios shipped with etsmc."""
    for name in shipped_scenarios():
        typer.echo(f"{name:16s} {load_scenario(name).description}")


@app.command()
def study(name: Annotated[str, typer.Argument(help="Study to run: exp1-sensitivity.")],
          out: Annotated[Path, typer.Option("--out", "-o")] = Path("out")) -> None:
    """Run a study beyond the article (its Markdown report goes to OUT/studies/)."""
    from etsmc.experiments import studies

    if name not in studies.STUDIES:
        fail(f"unknown study {name!r}; allowed: {', '.join(studies.STUDIES)}")
    _check_writable(out)
    path = studies.STUDIES[name](out, log=typer.echo)
    typer.echo(f"{name}: wrote {path}")


def _check_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        fail(f"{out}: cannot create output directory ({exc.strerror})")
    if not out.is_dir():
        fail(f"{out}: not a directory")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    sys.exit(main())
