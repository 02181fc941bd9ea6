"""etsmc: event-triggered sliding-mode control of differential-drive robots.

Quick use::

    import etsmc
    sc = etsmc.load_scenario("exp1_case1")
    res = etsmc.simulate(sc)
    print(etsmc.tracking_metrics(res, sc.metrics))
"""

from __future__ import annotations

__version__ = "0.1.0"

from etsmc.config import Scenario, ScenarioError, load_scenario, parse_scenario, shipped_scenarios
from etsmc.metrics import MetricsParams, tracking_metrics
from etsmc.result import Result
from etsmc.simulate import simulate

__all__ = [
    "MetricsParams",
    "Result",
    "Scenario",
    "ScenarioError",
    "__version__",
    "load_scenario",
    "parse_scenario",
    "shipped_scenarios",
    "simulate",
    "tracking_metrics",
]
