"""Two studies of the actuator stage (beyond the article), on Experiment 1 Case 1.

``etsmc study saturation --out DIR``: wheel-speed and acceleration limits, with the observer's
input term fed the applied command or the commanded one (``actuator.observer_sees``): what
saturation does to the observer.

``etsmc study faults --out DIR``: the faults the article names as future work, each from
t = 20 s on one wheel (loss of effectiveness, a bias, a stuck wheel; a free-spinning wheel on the
dynamic plant): which ones the observer absorbs as a matched disturbance, which break the loop.

Each writes ``DIR/studies/<name>.md`` and ``<name>.csv``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from pathlib import Path

from etsmc.config import load_scenario
from etsmc.experiments.tables import csv_text, markdown_rows
from etsmc.metrics import run_metrics
from etsmc.result import write_text_atomic
from etsmc.simulate import simulate

LIMITS = {
    "none": {},
    "wheel 40 rad/s": {"wheel_speed_max": 40.0},
    "wheel 30 rad/s": {"wheel_speed_max": 30.0},
    "wheel 20 rad/s": {"wheel_speed_max": 20.0},
    "v 1.5 m/s, omega 2 rad/s": {"v_max": 1.5, "omega_max": 2.0},
    "accel 2 m/s^2, 4 rad/s^2": {"accel_max": 2.0, "alpha_max": 4.0},
}
FAULT_START = 20.0
FAULTS = {
    "none": ([], "kinematic"),
    "effectiveness 0.8 (right)": ([{"kind": "effectiveness", "value": 0.8}], "kinematic"),
    "effectiveness 0.5 (right)": ([{"kind": "effectiveness", "value": 0.5}], "kinematic"),
    "effectiveness 0.2 (right)": ([{"kind": "effectiveness", "value": 0.2}], "kinematic"),
    "bias +2 rad/s (right)": ([{"kind": "bias", "value": 2.0}], "kinematic"),
    "bias +8 rad/s (right)": ([{"kind": "bias", "value": 8.0}], "kinematic"),
    "stuck (right)": ([{"kind": "stuck"}], "kinematic"),
    "none, dynamic plant": ([], "dynamic"),
    "free-spinning (right), dynamic plant": ([{"kind": "free"}], "dynamic"),
}


def _run(sc) -> dict:
    """The study's columns of one run, from the metric registry (:mod:`etsmc.metrics`); the
    steady-state errors only for a run that finished."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(sc)
    m = run_metrics(res, sc.metrics)
    late = (lambda key: m[key] if res.finished and m[key] is not None else math.nan)
    return {"status": res.status, "position_error": late("position_error"),
            "heading_error": late("max_theta"), "saturated_fraction": m["saturated_fraction"],
            "peak_v": m["peak_v"], "peak_v_applied": m["peak_v_applied"],
            "energy": m["energy"], "energy_applied": m["energy_applied"],
            "dhat_max_1": late("dhat_max_1"), "message": res.message}


def _table(rows: list[dict]) -> str:
    return markdown_rows(rows, [k for k in rows[0] if k != "message"])


def saturation(out: Path, log: Callable[[str], None] = print) -> Path:
    """The saturation study (module docstring)."""
    base = load_scenario("exp1_case1")
    rows = []
    for label, lim in LIMITS.items():
        for sees in ("limited", "applied", "commanded"):
            act = {"kind": "limited", "observer_sees": sees, **lim}
            rows.append({"limits": label, "observer_sees": sees,
                         **_run(base.replace(actuator=act))})
    log("  saturation study: done")
    directory = Path(out) / "studies"
    write_text_atomic(directory / "saturation.csv", csv_text(rows))
    text = ("# Actuator saturation and the observer\n\nCommand: `etsmc study saturation --out "
            "DIR`. Experiment 1 Case 1 (proposed controller, adaptive observer) on the kinematic "
            "plant with the limits of each row (`[actuator] kind = \"limited\"`, wheel radius "
            "0.05 m, track width 0.3 m), the observer's input term fed the limited command "
            "(`observer_sees = \"limited\"`, the default), the applied one (the same without "
            "faults) or the commanded one. Every column is a metric of `etsmc.metrics` (its "
            "definition in the documentation's metric table): position_error, heading_error "
            "(`max_theta`) and dhat_max_1 over t >= 30 s, for runs that finished; "
            "saturated_fraction: the share of steps whose applied command differs from the "
            "commanded one; peak and energy (4.9) of the commanded and the applied command.\n\n"
            + _table(rows))
    path = directory / "saturation.md"
    write_text_atomic(path, text)
    return path


def faults(out: Path, log: Callable[[str], None] = print) -> Path:
    """The fault study (module docstring)."""
    base = load_scenario("exp1_case1")
    rows = []
    for label, (fault_list, plant) in FAULTS.items():
        for sees in ("limited", "applied"):
            act = {"kind": "limited", "observer_sees": sees, "wheel_speed_max": 40.0,
                   "faults": [f | {"wheel": "right", "start": FAULT_START} for f in fault_list]}
            rows.append({"fault": label, "observer_sees": sees,
                         **_run(base.replace(actuator=act, plant={"kind": plant}))})
    log("  fault study: done")
    directory = Path(out) / "studies"
    write_text_atomic(directory / "faults.csv", csv_text(rows))
    text = ("# Actuator faults\n\nCommand: `etsmc study faults --out DIR`. Experiment 1 Case 1 "
            f"(proposed controller, adaptive observer), wheel speeds limited to 40 rad/s, each fault on "
            f"the right wheel from t = {FAULT_START:g} s (`[actuator] faults`), the observer fed "
            "the limited command before the fault (it does not know the fault) or the applied "
            "one (it measures the wheel speeds); errors over t >= 30 s. A fault changes the "
            "applied command by a wheel-speed error, which enters the loop as a matched "
            "disturbance of (2.4): the observer absorbs it when the disturbance it makes stays "
            "within what the observer and the switching gains handle. A `degraded` status with a "
            "small error means the estimate left Assumption 3's bound of the declared "
            "disturbance, which the fault enlarges (the run's message says so).\n\n"
            + _table(rows))
    path = directory / "faults.md"
    write_text_atomic(path, text)
    return path
