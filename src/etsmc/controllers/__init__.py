"""Controllers, one module each: each registers its kind (:mod:`etsmc.components`), so a new
controller is one new file here (or a plug-in's); :data:`CONTROLLERS` lists every registered kind."""

from __future__ import annotations

from etsmc.controllers.fc import FCController
from etsmc.controllers.fsmc import FSMCController
from etsmc.controllers.nath import NathController
from etsmc.controllers.proposed import ProposedController
from etsmc.controllers.proposed_et import ProposedETController

__all__ = ["CONTROLLERS", "FCController", "FSMCController", "NathController", "ProposedController",
           "ProposedETController"]


def __getattr__(name: str):
    """``CONTROLLERS``: the registered controller kinds (:func:`etsmc.components.kinds`), shipped and
    installed alike."""
    if name == "CONTROLLERS":
        from etsmc.components import kinds

        return kinds("controller")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
