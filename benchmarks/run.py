"""etsmc benchmarks: ``python benchmarks/run.py`` (add ``--quick`` for a shorter run).

Prints, after warm-up and with logging included:

- steps per second of one Experiment 1 run (the proposed controller) through ``etsmc.engine.run``
  on the compiled engine (what ``etsmc run`` / ``reproduce`` use; Monte Carlo chunks run the same
  compiled loop), result arrays included;
- the same for the hand-fused compiled loop of ``benchmarks/ceiling.py``, and the ratio;
- steps per second of every shipped scenario (each controller / observer / trigger combination
  the article uses);
- robot-steps per second of a Monte Carlo batch on every core (median of 7 batches), and its
  ratio to the one-run figure, each batch timed right after one run (median of the 7 ratios:
  a shared machine's load changes between the start of the script and its end);
- the wall time of ``etsmc reproduce`` (every experiment, figure and table) from a cold start,
  i.e. with an empty numba cache (compilation included), and warm.

Each figure is set beside its target from the project's issues; the script never fails on a
missed target, it reports it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def timed(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` over ``repeat`` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def single_run(repeat: int) -> dict:
    from ceiling import fused

    import etsmc
    from etsmc.engine import disturbance_table, run
    from etsmc.simulate import build_loop

    sc = etsmc.load_scenario("exp1_case1")
    lp = build_loop(sc)
    n = lp.n_steps + 1
    res = run(lp)
    t_engine = timed(lambda: run(lp), repeat)

    o, c, s = sc.observer, sc.controller, sc.surface
    flogs = [np.zeros((n, m)) for m in (3, 3, 2, 2, 2, 2, 2)]
    args = (n, lp.dt, lp.q0, lp.ref, s.pack()[1:], s.lam, c.beta1, c.beta2, c.k, c.k_s,
            c.lam_s, c.switching_width, np.array(o.kappa1), np.array(o.kappa2),
            np.array(o.mu1), np.array(o.r0), np.array(o.mu2), np.array(o.mu3),
            np.array(o.epsilon), o.sat_k, o.sat_iota, lp.observer_z0[:8].copy())

    def ceiling():  # the disturbance table is part of the work, as in the engine's run()
        fused(*args, disturbance_table(lp), *flogs)

    t_ceiling = timed(ceiling, repeat)
    agree = float(np.max(np.abs(flogs[1] - res.E)))
    # etsmc.simulate as a user calls it, set-up included (the run guard's report is computed once
    # per scenario object, build_loop, the result and its diagnosis every time), on Euler
    # (rounds of 5 calls each, the ratio taken per round: a shared machine's speed drifts)
    euler = sc.replace(**{"simulation.integrator": "euler"})
    ratios, sims = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the article's gains violate some of its conditions
        for _ in range(max(3, repeat // 3)):
            t_s = timed(lambda: etsmc.simulate(euler), 5)
            t_c = timed(ceiling, 5)
            ratios.append(t_s / t_c)
            sims.append(t_s)
    return {"steps": n, "engine": n / t_engine, "ceiling": n / t_ceiling,
            "ceiling_max_abs_diff_E": agree, "engine_ms": 1e3 * t_engine, "loop": lp,
            "simulate_ms": 1e3 * statistics.median(sims), "simulate_ratio":
            statistics.median(ratios), "simulate_ratio_range": (min(ratios), max(ratios))}


def one_run_rate(lp, repeat: int):
    """``f()``: steps per second of one run of ``lp`` on the compiled engine, median of
    ``repeat``, as :func:`single_run` measures it."""
    from etsmc.engine import run

    return lambda: (lp.n_steps + 1) / timed(lambda: run(lp), repeat)


def every_scenario(repeat: int) -> list[tuple[str, str, float]]:
    """Steps per second of ``etsmc.engine.run`` on every shipped scenario (every combination the
    article uses goes through the same compiled loop)."""
    import etsmc
    from etsmc.engine import run
    from etsmc.simulate import build_loop

    rows = []
    for name in etsmc.shipped_scenarios():
        sc = etsmc.load_scenario(name)
        if sc.plant.kind == "mujoco":  # stepped from Python: its cost is in docs/mujoco.md
            continue
        lp = build_loop(sc)
        combo = f"{sc.controller.kind} + {sc.observer.kind} + {sc.trigger.kind}"
        if (sc.sensor.kind, sc.actuator.kind, sc.plant.kind) != ("ideal", "ideal", "kinematic"):
            combo += f" ({sc.sensor.kind}, {sc.actuator.kind}, {sc.plant.kind})"
        rows.append((name, combo, (lp.n_steps + 1) / timed(lambda lp=lp: run(lp), repeat)))
    return rows


def _chunk(args):
    from etsmc.montecarlo import run_chunk

    t0 = time.perf_counter()
    rows = run_chunk(*args)
    return len(rows), time.perf_counter() - t0


def batch(runs_per_worker: int, repeat: int, one_run) -> dict:
    """Median wall time of ``repeat`` batches of ``runs_per_worker`` runs on every worker, each
    batch timed right after ``one_run()`` (steps per second of one run) so that the ratio of the
    two is taken on the same state of a shared machine, round by round."""
    import etsmc
    from etsmc.montecarlo import run_chunk

    sc = etsmc.load_scenario("mc_exp1_robustness")
    js = sc.model_dump_json()
    run_chunk(js, 0, 2, 0)  # compile before forking: the workers inherit the compiled kernels
    workers = os.cpu_count() or 1
    steps = (int(round(sc.simulation.duration / sc.simulation.dt)) + 1) * workers * runs_per_worker
    with ProcessPoolExecutor(workers, mp_context=get_context("fork")) as pool:
        list(pool.map(_chunk, [(js, 0, 2, 0)] * workers))  # warm every worker
        parts = [(js, i * runs_per_worker, (i + 1) * runs_per_worker, 0) for i in range(workers)]
        walls, ratios = [], []
        for _ in range(repeat):
            single = one_run()
            t0 = time.perf_counter()
            done = list(pool.map(_chunk, parts))
            walls.append(time.perf_counter() - t0)
            ratios.append(steps / walls[-1] / single)
        wall = statistics.median(walls)
    return {"workers": workers, "runs": sum(n for n, _ in done), "wall_s": wall, "repeat": repeat,
            "robot_steps_per_s": steps / wall, "ratio": statistics.median(ratios),
            "ratio_range": (min(ratios), max(ratios))}


def reproduce_wall(cold: bool) -> float:
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmp:
        if cold:
            env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "numba-cache")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "etsmc.cli", "reproduce", "--out",
                        str(Path(tmp) / "out")], check=True, env=env, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def verdict(ok: bool) -> str:
    return "meets target" if ok else "MISSES target"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions, smaller batch")
    ap.add_argument("--no-reproduce", action="store_true", help="skip the etsmc reproduce timing")
    a = ap.parse_args()
    print(f"etsmc benchmarks on {os.cpu_count()} cores, Python {sys.version.split()[0]}")
    s = single_run(5 if a.quick else 30)
    print(f"\none run, Experiment 1 Case 1, {s['steps']} steps, logging included:")
    print(f"  compiled engine (etsmc.engine.run):         {s['engine'] / 1e6:6.2f} M steps/s"
          f"  ({s['engine_ms']:.2f} ms per 60 s run)  target >= 3 M: {verdict(s['engine'] >= 3e6)}")
    print(f"  hand-fused ceiling (benchmarks/ceiling.py): {s['ceiling'] / 1e6:6.2f} M steps/s"
          f"  (max |E - E_engine| = {s['ceiling_max_abs_diff_E']:.1e})")
    r = s["ceiling"] / s["engine"]
    print(f"  ceiling / engine = {r:4.2f}x  target <= 2x: {verdict(r <= 2.0)}")
    r, (lo, hi) = s["simulate_ratio"], s["simulate_ratio_range"]
    print(f"  etsmc.simulate (Euler, set-up, guard and diagnosis included): {s['simulate_ms']:.2f} ms"
          f" = {r:4.2f}x the ceiling (median of rounds, {lo:.2f}-{hi:.2f}x)  target <= 2x: "
          f"{verdict(r <= 2.0)}")
    print("\nevery shipped scenario (etsmc.engine.run, after warm-up):")
    for name, combo, rate in every_scenario(3 if a.quick else 10):
        print(f"  {name:20s} {combo:36s} {rate / 1e6:6.2f} M steps/s")
    b = batch(250 if a.quick else 1000, 1 if a.quick else 7, one_run_rate(s["loop"], 10))
    print(f"\nbatch: {b['runs']} runs on {b['workers']} worker processes in {b['wall_s']:.2f} s "
          f"(median of {b['repeat']}): "
          f"{b['robot_steps_per_s'] / 1e6:.2f} M robot-steps/s  target >= 8 M: "
          f"{verdict(b['robot_steps_per_s'] >= 8e6)}")
    lo, hi = b["ratio_range"]
    print(f"  batch / one run = {b['ratio']:4.2f}x (median of {b['repeat']} rounds, each timing one "
          f"run then a batch; {lo:.2f}-{hi:.2f}x)  target >= 1.7x: {verdict(b['ratio'] >= 1.7)}")
    if not a.no_reproduce:
        cold, warm = reproduce_wall(True), reproduce_wall(False)
        print(f"\netsmc reproduce (every experiment, figure, table): cold start (empty numba "
              f"cache) {cold:.1f} s, warm {warm:.1f} s  target < 30 s cold: {verdict(cold < 30)}")


if __name__ == "__main__":
    main()
