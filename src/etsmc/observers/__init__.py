"""Disturbance observers, one module each: each registers its kind (:mod:`etsmc.components`);
:data:`OBSERVERS` lists every registered kind."""

from __future__ import annotations

from etsmc.observers.adaptive import AdaptiveObserver
from etsmc.observers.do1 import Do1Observer
from etsmc.observers.do2 import Do2Observer
from etsmc.observers.null import NullObserver

__all__ = ["OBSERVERS", "AdaptiveObserver", "Do1Observer", "Do2Observer", "NullObserver"]


def __getattr__(name: str):
    """``OBSERVERS``: the registered observer kinds (:func:`etsmc.components.kinds`), shipped and
    installed alike."""
    if name == "OBSERVERS":
        from etsmc.components import kinds

        return kinds("observer")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
