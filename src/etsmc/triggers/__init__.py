"""Triggers: the rule that decides when the sensor side sends a new sample.

Contract (:mod:`etsmc.components.contract`, as for every role): a trigger holds only its
parameters, packed by ``pack(ctx)``; its memory ``w`` (1-D ``float64``) starts at
``initial_state(ctx)`` and is owned by the engine; the kernel updates it in place and returns it:

``check(p, w, t, E, d_hat, E_sent, d_sent, ref) -> (event, w)``

says whether a new sample is sent at time ``t`` given the current error ``E`` (3-tuple), the
estimate ``d_hat`` (2-tuple), the last values sent and the reference row ``ref`` (the sensor side
computes ``E`` and so knows the reference). The engine always samples at ``t = 0``; between events it holds
the last command (zero-order hold).
"""

from __future__ import annotations

from etsmc.triggers.article import ArticleTrigger
from etsmc.triggers.every_step import EveryStep
from etsmc.triggers.nath import NathTrigger
from etsmc.triggers.periodic import Periodic

__all__ = ["TRIGGERS", "ArticleTrigger", "EveryStep", "NathTrigger", "Periodic"]


def __getattr__(name: str):
    """``TRIGGERS``: the registered trigger kinds (:func:`etsmc.components.kinds`), shipped and
    installed alike."""
    if name == "TRIGGERS":
        from etsmc.components import kinds

        return kinds("trigger")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
