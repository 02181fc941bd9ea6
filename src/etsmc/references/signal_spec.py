"""Signal records of scenario files: a constant plus a sum of sinusoids (:mod:`etsmc.signals`).

They live here, below :mod:`etsmc.config`, because the unicycle reference's ``v`` and ``omega``
are such signals and :mod:`etsmc.config` imports the reference kinds; :mod:`etsmc.config` uses
the same records for the disturbances.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Sinusoid(_Model):
    """One term ``amplitude sin(frequency t + phase)``."""

    amplitude: float
    frequency: float = Field(ge=0.0, description="angular frequency, rad/s")
    phase: float = Field(0.0, description="rad")


class SignalSpec(_Model):
    """A constant plus a sum of sinusoids."""

    constant: float = 0.0
    sinusoids: list[Sinusoid] = Field(default_factory=list)

    def channel(self) -> tuple[float, list[tuple[float, float, float]]]:
        return self.constant, [(s.amplitude, s.frequency, s.phase) for s in self.sinusoids]
