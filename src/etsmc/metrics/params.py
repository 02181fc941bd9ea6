"""The parameters of the metric definitions, and their packed form for the compiled reducer."""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field
from pydantic.dataclasses import dataclass

from etsmc.params import STRICT

SETTLE_FLOOR = 1e-12
"""Smallest relative settling band, m or rad: an error that is rounding noise all along (a robot
started on its reference) has settled, rather than "never settling" in a band of zero width."""
SATURATION_TOL = 1e-12
"""The applied command differs from the commanded one when a component differs by more than
``SATURATION_TOL (1 + |V|)``: the wheel-speed round trip of an actuator that changes nothing
leaves about 3e-16 of round-off, which is not saturation."""

# Packed parameters of etsmc.metrics.kernels.run_metrics_k (names of the offsets)
P_STEADY_START, P_SETTLE_FRACTION, P_SETTLE_BAND, P_SETTLE_HOLD = range(4)
N_PARAMS = 4


@dataclass(frozen=True, config=STRICT)
class MetricsParams:
    """Parameters of the metric definitions (:mod:`etsmc.metrics`)."""

    settle_fraction: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.01
    """Settling band relative to the peak absolute error (dimensionless)."""
    settle_band: Annotated[float, Field(gt=0.0)] | None = None
    """Absolute settling band (m or rad); overrides ``settle_fraction`` when set."""
    steady_start: Annotated[float, Field(ge=0.0)] = 30.0
    """Start of the steady-state window for MAX, s."""
    settle_hold: Annotated[float, Field(ge=0.0)] = 1.0
    """Least time an error must stay in its band, to the end of the run, to count as settled, s
    (an error that enters the band in the last samples of a run has not been seen to settle)."""

    def pack(self) -> np.ndarray:
        """``[steady_start, settle_fraction, settle_band (nan: relative band), settle_hold]``."""
        band = math.nan if self.settle_band is None else self.settle_band
        return np.array([self.steady_start, self.settle_fraction, band, self.settle_hold],
                        dtype=np.float64)
