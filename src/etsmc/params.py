"""Shared configuration for parameter records.

Parameter records are frozen pydantic dataclasses: validated at construction (type, range,
unknown keys), immutable afterwards, one record per parameter set, defaults equal to the
article's values.

Validation is strict (:data:`STRICT`): a number must be given as a number (``"0.5"`` or ``true``
where a number goes is an error; an integer where a float goes is accepted), an integer as an
integer (``1.5`` or ``1.0`` where an integer goes is an error), a pair as a tuple, and NaN or
infinity is never accepted. Scenario files reach these records through
:mod:`etsmc.config`, which validates the file's data in pydantic's JSON mode, where a TOML
array is a valid tuple; constructed from Python, a record wants a tuple for a pair.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import ConfigDict, Field

STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=True)
"""Unknown keys are errors; types are strict (ints are accepted where floats are expected);
NaN and infinity are rejected."""

Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]
UnitInterval = Annotated[float, Field(gt=0.0, lt=1.0)]
Pair = tuple[Positive, Positive]
"""Per-channel positive gains ``(i = 1, 2)``."""


def keys_overlap(a: str, b: str) -> bool:
    """The dotted scenario keys ``a`` and ``b`` name the same value, or one holds the other
    (``"observer.kappa1"`` and ``"observer.kappa1.0"``)."""
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


class StageWarning(UserWarning):
    """A stage's settings that are valid but do less than they seem to (faults that compose on
    one wheel, a quantisation below round-off): said once, in one line."""
