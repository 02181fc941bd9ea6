"""Controllers, one module each; :data:`CONTROLLERS` maps a scenario ``kind`` to its class."""

from __future__ import annotations

from etsmc.controllers.fc import FCController
from etsmc.controllers.fsmc import FSMCController
from etsmc.controllers.nath import NathController
from etsmc.controllers.proposed import ProposedController
from etsmc.controllers.proposed_et import ProposedETController

CONTROLLERS = {cls.name: cls for cls in (ProposedController, ProposedETController, FSMCController,
                                         FCController, NathController)}
