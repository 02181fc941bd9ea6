"""Regenerate the regression values: ``python tests/regression/regenerate.py``.

Runs the shipped Experiment 1 scenarios and writes their metrics to ``exp1_metrics.json``. The
values are produced by etsmc itself; regenerate them (and say why in the commit) whenever a
change to the numerics is intended. Written as standard JSON: an undefined value (a settling time
of an error that never settles) is ``null``.
"""

from pathlib import Path

from etsmc.experiments.exp1 import CASES, run_case
from etsmc.metrics import tracking_metrics
from etsmc.result import dumps_json


def main() -> None:
    out = {}
    for case in CASES:
        out[case] = {label: tracking_metrics(res, sc.metrics)
                     for label, (sc, res) in run_case(case).items()}
    path = Path(__file__).with_name("exp1_metrics.json")
    path.write_text(dumps_json(out) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
