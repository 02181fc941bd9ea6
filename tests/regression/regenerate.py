"""Regenerate the regression values: ``python tests/regression/regenerate.py``.

Runs the shipped Experiment 1 scenarios and writes their metrics to ``exp1_metrics.json``. The
values are produced by etsmc itself; regenerate them (and say why in the commit) whenever a
change to the numerics is intended.
"""

import json
from pathlib import Path

from etsmc.experiments.exp1 import CASES, run_case
from etsmc.metrics import tracking_metrics


def main() -> None:
    out = {}
    for case in CASES:
        out[case] = {label: tracking_metrics(res, sc.metrics)
                     for label, (sc, res) in run_case(case).items()}
    path = Path(__file__).with_name("exp1_metrics.json")
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
