"""Disturbance observers, one module each; :data:`OBSERVERS` maps a scenario ``kind`` to its class."""

from __future__ import annotations

from etsmc.observers.adaptive import AdaptiveObserver
from etsmc.observers.do1 import Do1Observer
from etsmc.observers.do2 import Do2Observer
from etsmc.observers.null import NullObserver

OBSERVERS = {cls.name: cls for cls in (AdaptiveObserver, Do1Observer, Do2Observer, NullObserver)}
