"""Controllers, one module each; :data:`CONTROLLERS` maps a scenario ``kind`` to its class."""

from __future__ import annotations

from etsmc.controllers.fc import FCController
from etsmc.controllers.fsmc import FSMCController
from etsmc.controllers.proposed import ProposedController

CONTROLLERS = {cls.name: cls for cls in (ProposedController, FSMCController, FCController)}
