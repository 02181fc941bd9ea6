"""Time ``etsmc bench``: ``python benchmarks/bench.py [--repeat N] [--full-repeat M]``.

Runs the command (a new process each time, as a user would, every entry of the suite) on the
quick tier ``N`` times and on the full tier ``M`` times, each into a fresh folder, after one
warm-up run of the quick tier (which compiles the engine if the numba cache is cold; its time is
printed as the cold time). Prints the machine, then each tier's median, minimum and maximum wall
time beside its target (quick < 90 s, full < 10 min, issue 21); never fails on a missed target.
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

TARGETS = {"quick": 90.0, "full": 600.0}
"""Wall-time targets of the tiers, s (issue 21)."""


def once(tier: str) -> float:
    """Wall time of one ``etsmc bench --suite TIER`` in a new process and a new folder, s."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "etsmc.cli", "bench", "--suite", tier, "--out",
                        str(Path(tmp) / "out"), "--no-progress", "--quiet"], check=True,
                       stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main() -> None:
    from latency import machine

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of the quick tier")
    ap.add_argument("--full-repeat", type=int, default=2, help="runs of the full tier")
    args = ap.parse_args()
    print(f"etsmc bench timings on {machine()}")
    print(f"  (ETSMC_CACHE_DIR={os.environ.get('ETSMC_CACHE_DIR', '~/.cache/etsmc')})")
    print(f"  first quick run (warm-up, compiles the engine if the cache is cold): "
          f"{once('quick'):.1f} s")
    for tier, n in (("quick", args.repeat), ("full", args.full_repeat)):
        if n < 1:
            continue
        times = [once(tier) for _ in range(n)]
        med = statistics.median(times)
        verdict = "meets" if med < TARGETS[tier] else "MISSES"
        print(f"  {tier}: median {med:.1f} s, range {min(times):.1f}-{max(times):.1f} s over "
              f"{n} runs; target < {TARGETS[tier]:.0f} s: {verdict}")


if __name__ == "__main__":
    main()
