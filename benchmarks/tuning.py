"""Tuning benchmark: ``python benchmarks/tuning.py`` (``--trials``, ``--workers``).

Prints the wall time of ``etsmc tune tune_exp1`` (200 trials, each scored on 50 runs of
Experiment 1, 60 s at 0.01 s) on every core, after one warm-up study of a few trials (numba's
cache and the imports warm), beside the target (under 2 minutes); with ``--checks`` instead,
what a trial's constrained check rows cost beside its robustness set, for each shipped tuning
study; and, with ``--profile``, where
one Monte Carlo chunk's time goes: the compiled batch against the per-run work in Python
(sampling, validation, packing), under ``cProfile`` and, without the profiler's own cost per
call, by wall clocks around each step of the chunk (median of 5 chunks).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
import warnings
from pathlib import Path


def study(trials: int, workers: int) -> float:
    from etsmc.tuning import run_tune

    with tempfile.TemporaryDirectory() as tmp:
        run_tune("tune_exp1", 4, Path(tmp) / "warm", workers=1, progress=False,
                 log=lambda _: None)
        t0 = time.perf_counter()
        res = run_tune("tune_exp1", trials, Path(tmp) / "study", workers=workers,
                       progress=False, log=lambda _: None)
        wall = time.perf_counter() - t0
    assert res["complete"] == trials
    return wall


def profile_chunk(runs: int = 250) -> None:
    import etsmc
    from etsmc import montecarlo as mc

    js = etsmc.load_scenario("mc_exp1_robustness").model_dump_json()
    mc.run_chunk(js, 0, 2, 0)
    prof = cProfile.Profile()
    prof.enable()
    mc.run_chunk(js, 1000, 1000 + runs, 0)
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt
    kernel = next(v[3] for k, v in stats.stats.items() if k[2] == "batch_metrics")
    print(f"\none chunk of {runs} runs of mc_exp1_robustness under cProfile: {total:.3f} s, "
          f"compiled batch {kernel:.3f} s ({100 * kernel / total:.0f} %), per-run Python "
          f"{total - kernel:.3f} s ({1e3 * (total - kernel) / runs:.2f} ms per run)")
    stats.sort_stats("cumulative").print_stats(12)


def time_chunk(runs: int = 1000, repeat: int = 5) -> None:
    """Wall time of each step of one chunk of ``runs`` runs, per run, median of ``repeat``
    chunks: the functions ``run_batch`` calls, each wrapped in a clock (about 0.2 us a call)."""
    import importlib
    import statistics

    import etsmc
    from etsmc import montecarlo as mc

    packing = importlib.import_module("etsmc.simulate")  # etsmc.simulate is also a function
    js = etsmc.load_scenario("mc_exp1_robustness").model_dump_json()
    mc.run_chunk(js, 0, 2, 0)
    spent: dict[str, float] = {}

    def clocked(name, fn):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
        return wrapper

    steps = {"drawing (_draw)": (mc, "_draw"), "run scenario (_run_scenario)": (mc, "_run_scenario"),
             "packing (build_loop)": (packing, "build_loop"),
             "compiled batch (batch_metrics)": (mc, "batch_metrics"), "judging (_judge)": (mc, "_judge")}
    saved = {name: getattr(mod, attr) for name, (mod, attr) in steps.items()}
    rows: dict[str, list[float]] = {name: [] for name in [*steps, "rest (stacking, rows)", "whole chunk"]}
    try:
        for name, (mod, attr) in steps.items():
            setattr(mod, attr, clocked(name, saved[name]))
        for _ in range(repeat):
            spent.clear()
            t0 = time.perf_counter()
            mc.run_chunk(js, 1000, 1000 + runs, 0)
            whole = time.perf_counter() - t0
            for name in steps:
                rows[name].append(spent.get(name, 0.0))
            rows["rest (stacking, rows)"].append(whole - sum(spent.values()))
            rows["whole chunk"].append(whole)
    finally:
        for name, (mod, attr) in steps.items():
            setattr(mod, attr, saved[name])
    print(f"\none chunk of {runs} runs of mc_exp1_robustness, wall clocks, median of {repeat}:")
    for name, values in rows.items():
        t = statistics.median(values)
        print(f"  {name:32s} {1e6 * t / runs:8.1f} us per run")


def check_cost(repeat: int = 5) -> None:
    """Per trial of each shipped tuning study (at the scenario's own gains): the robustness set
    in the compiled batch, ``etsmc check`` of the nominal scenario alone, and of the nominal
    scenario and every run (what a trial's constrained rows cost); median and range of
    ``repeat`` repeats, after one call of each."""
    import statistics

    from etsmc.checks import check
    from etsmc.tuning.evaluate import check_reports, score
    from etsmc.tuning.scenario import (
        base_data,
        load_tune_scenario,
        nominal_values,
        shipped_tuning,
        trial_scenario,
    )

    def clock(fn) -> str:
        fn()
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return (f"{1e3 * statistics.median(times):7.1f} ms ({1e3 * min(times):.1f}-"
                f"{1e3 * max(times):.1f})")

    print(f"\nper trial, median (range) of {repeat}: robustness set | check, nominal | "
          "check, nominal and every run")
    for name in shipped_tuning():
        ts = load_tune_scenario(name)
        sc = trial_scenario(base_data(ts.scenario), ts.spec, nominal_values(ts.scenario, ts.spec))
        spec, js = ts.spec, sc.model_dump_json()
        batch = clock(lambda js=js, spec=spec: score(js, spec.runs, spec.seed))
        nominal = clock(lambda sc=sc: check(sc))
        every = clock(lambda sc=sc, spec=spec: check_reports(spec, sc))
        print(f"  {name:20s} {spec.runs:3d} runs: {batch} | {nominal} | {every}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--profile", action="store_true", help="profile one Monte Carlo chunk")
    ap.add_argument("--checks", action="store_true", help="only the cost of a trial's check "
                    "rows, nominal against every run of the robustness set")
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    if a.checks:
        check_cost()
        return
    wall = study(a.trials, a.workers)
    print(f"etsmc tune tune_exp1: {a.trials} trials x 50 runs of Experiment 1 on {a.workers} "
          f"worker process(es) in {wall:.1f} s  target < 120 s: "
          f"{'meets target' if wall < 120 else 'MISSES target'}")
    if a.profile:
        profile_chunk()
        time_chunk()


if __name__ == "__main__":
    main()
