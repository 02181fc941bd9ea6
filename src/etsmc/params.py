"""Shared configuration for parameter records.

Parameter records are frozen pydantic dataclasses: validated at construction (type, range,
unknown keys), immutable afterwards, one record per parameter set, defaults equal to the
article's values.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import ConfigDict, Field

STRICT = ConfigDict(extra="forbid", strict=False, validate_default=True)
"""Unknown keys are errors; ints are accepted where floats are expected."""

Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]
UnitInterval = Annotated[float, Field(gt=0.0, lt=1.0)]
Pair = tuple[Positive, Positive]
"""Per-channel positive gains ``(i = 1, 2)``."""
