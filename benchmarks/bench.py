"""Time ``etsmc bench``: ``python benchmarks/bench.py [--repeat N] [--full-repeat M]
[--mujoco-repeat K] [--workers W]``.

Runs the command (a new process each time, as a user would, every entry of the suite, ``W``
worker processes) on the quick tier ``N`` times, on the full tier ``M`` times and on the MuJoCo
tier ``K`` times (where the mujoco extra is installed), each into a fresh folder, after one
warm-up run of the quick tier (which compiles the engine if the numba cache is cold; its time is
printed as the cold time). Prints the machine and its load average before each tier, then each
tier's median, minimum and maximum wall time beside its target (quick < 90 s, full < 10 min,
issue 21; the MuJoCo tier has none); never fails on a missed target.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

TARGETS = {"quick": 90.0, "full": 600.0, "mujoco": None}
"""Wall-time targets of the tiers, s (issue 21; none for the MuJoCo tier)."""


def once(tier: str, workers: int = 1) -> float:
    """Wall time of one ``etsmc bench --suite TIER`` in a new process and a new folder, s."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "etsmc.cli", "bench", "--suite", tier, "--out",
                        str(Path(tmp) / "out"), "--no-progress", "--quiet", "--workers",
                        str(workers)], check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def load() -> str:
    """The machine's load averages over 1, 5 and 15 minutes (where the OS gives them)."""
    try:
        return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except (AttributeError, OSError):
        return "load average unknown"


def main() -> None:
    from latency import machine

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of the quick tier")
    ap.add_argument("--full-repeat", type=int, default=2, help="runs of the full tier")
    ap.add_argument("--mujoco-repeat", type=int, default=1, help="runs of the MuJoCo tier")
    ap.add_argument("--workers", type=int, default=1, help="--workers of each run")
    args = ap.parse_args()
    print(f"etsmc bench timings on {machine()}, --workers {args.workers}")
    print(f"  (ETSMC_CACHE_DIR={os.environ.get('ETSMC_CACHE_DIR', '~/.cache/etsmc')})")
    print(f"  {load()}")
    print(f"  first quick run (warm-up, compiles the engine if the cache is cold): "
          f"{once('quick', args.workers):.1f} s")
    import importlib.util

    mujoco = importlib.util.find_spec("mujoco") is not None
    for tier, n in (("quick", args.repeat), ("full", args.full_repeat),
                    ("mujoco", args.mujoco_repeat if mujoco else 0)):
        if n < 1:
            continue
        before = load()
        times = [once(tier, args.workers) for _ in range(n)]
        med = statistics.median(times)
        target = TARGETS[tier]
        verdict = ("no target" if target is None else
                   f"target < {target:.0f} s: {'meets' if med < target else 'MISSES'}")
        print(f"  {tier}: median {med:.1f} s, range {min(times):.1f}-{max(times):.1f} s over "
              f"{n} runs; {verdict} ({before} when it started, {load()} at its end)")
    if not mujoco:
        print("  mujoco: not timed (the mujoco extra is not installed)")


if __name__ == "__main__":
    main()
