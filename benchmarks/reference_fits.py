"""Time validating the benchmark suite's fitted references: ``python benchmarks/reference_fits.py
[--repeat N]``.

For each ``[reference]`` section of the shipped suite that is fitted (``waypoints``,
``polyline``, ``csv``), the wall time of building its record as a scenario file does (JSON,
strict, the suite's folder for a relative file) ``N`` times with the process's cache of fitted
paths emptied before each (a first use: what every build cost before issue 21) and ``N`` times
with it filled (every later build of the same section: another entry, run or trial). Prints the
machine, then per section the median and range (ms) of each.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def main() -> None:
    from latency import machine
    from pydantic import TypeAdapter

    from etsmc.bench.suite import SCENARIO_FILES, load_suite
    from etsmc.references import CsvReference, PolylineReference, WaypointsReference, polyline, recorded, waypoints

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="builds of each section, each way")
    args = ap.parse_args()
    kinds = {"waypoints": (WaypointsReference, waypoints._FITS),
             "polyline": (PolylineReference, polyline._PATHS),
             "csv": (CsvReference, recorded._FITS)}
    print(f"reference builds on {machine()}")
    suite = load_suite()
    for name, task in suite.references.items():
        kind = task.reference.get("kind")
        if kind not in kinds:
            continue
        cls, cache = kinds[kind]
        adapter, text = TypeAdapter(cls), json.dumps(task.reference)

        def build(adapter=adapter, text=text):
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                adapter.validate_json(text, context={"base_dir": str(SCENARIO_FILES)})
            return 1e3 * (time.perf_counter() - t0)

        first = []
        for _ in range(args.repeat):
            cache.cache_clear()
            first.append(build())
        again = [build() for _ in range(args.repeat)]
        cells = [f"{statistics.median(x):.3g} ms ({min(x):.3g}-{max(x):.3g})"
                 for x in (first, again)]
        print(f"  {name} ({kind}): first build {cells[0]}, again {cells[1]}, "
              f"over {args.repeat} builds each")


if __name__ == "__main__":
    main()
