"""Tuning benchmark: ``python benchmarks/tuning.py`` (``--trials``, ``--workers``).

Prints the wall time of ``etsmc tune tune_exp1`` (200 trials, each scored on 50 runs of
Experiment 1, 60 s at 0.01 s) on every core, after one warm-up study of a few trials (numba's
cache and the imports warm), beside the target (under 2 minutes); and, with ``--profile``, where
one Monte Carlo chunk's time goes: the compiled batch against the per-run work in Python
(sampling, validation, packing).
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--profile", action="store_true", help="profile one Monte Carlo chunk")
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    wall = study(a.trials, a.workers)
    print(f"etsmc tune tune_exp1: {a.trials} trials x 50 runs of Experiment 1 on {a.workers} "
          f"worker process(es) in {wall:.1f} s  target < 120 s: "
          f"{'meets target' if wall < 120 else 'MISSES target'}")
    if a.profile:
        profile_chunk()


if __name__ == "__main__":
    main()
