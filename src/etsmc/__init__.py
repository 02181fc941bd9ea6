"""etsmc: event-triggered sliding-mode control of differential-drive robots.

Quick use::

    import etsmc
    sc = etsmc.load_scenario("exp1_case1")
    res = etsmc.simulate(sc)
    print(etsmc.tracking_metrics(res, sc.metrics))
    print(etsmc.check(sc).to_text())      # the article's conditions, from a priori bounds
"""

from __future__ import annotations

__version__ = "0.1.0"

from etsmc.checks import CheckError, check
from etsmc.config import Scenario, ScenarioError, load_scenario, parse_scenario, shipped_scenarios
from etsmc.metrics import MetricsParams, tracking_metrics
from etsmc.online import Tracker
from etsmc.result import Result
from etsmc.simulate import simulate

__all__ = [
    "CheckError",
    "MetricsParams",
    "Result",
    "Scenario",
    "ScenarioError",
    "Tracker",
    "__version__",
    "check",
    "load_scenario",
    "parse_scenario",
    "shipped_scenarios",
    "simulate",
    "tracking_metrics",
]
