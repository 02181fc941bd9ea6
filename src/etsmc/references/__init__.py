"""Reference trajectories, one kind per module, each a validated record told apart by ``kind``.

=================  ==========================================================================
``unicycle``       ``v_r(t)``, ``omega_r(t)`` signals from ``q_r(0)`` (the article's; default)
``line``           a straight line at constant speed (``omega_r = 0``: fails Assumption 1)
``figure_eight``   Gerono's lemniscate, every column in closed form
``waypoints``      a quintic (or cubic) spline through points, timed or at a speed
``polyline``       straight segments at a speed, corners rounded by arcs (and clothoids)
``csv``            a recorded ``t, x, y[, theta]`` path, smoothed by a spline
=================  ==========================================================================

Every kind has ``sample(t) -> (len(t), 7)`` (columns :data:`etsmc.reference.REF_COLUMNS`),
``end_time``, ``check_horizon(duration)``, ``check_limits(duration, v_max, omega_max)`` and
``bounds(duration, n)`` (Assumption 1's constants). See ``docs/references.md``.
"""

from __future__ import annotations

from etsmc.references.base import (
    ReferenceBounds,
    ReferenceInputError,
    ReferenceWarning,
    check_limits,
    planar_kinematics,
    sampled_bounds,
)
from etsmc.references.figure_eight import FigureEightReference
from etsmc.references.line import LineReference
from etsmc.references.polyline import PolylineReference
from etsmc.references.recorded import CsvReference, read_recording
from etsmc.references.signal_spec import SignalSpec, Sinusoid
from etsmc.references.unicycle import UnicycleReference
from etsmc.references.waypoints import WaypointsReference

REFERENCE_KINDS = (UnicycleReference, LineReference, FigureEightReference, WaypointsReference,
                   PolylineReference, CsvReference)
"""The shipped reference records, the default (``unicycle``) first; each registers itself
(:mod:`etsmc.components`), as a plug-in's reference kind does, and the scenario schema reads the
registry."""
DEFAULT_REFERENCE_KIND = UnicycleReference.kind

__all__ = [
    "DEFAULT_REFERENCE_KIND",
    "REFERENCE_KINDS",
    "CsvReference",
    "FigureEightReference",
    "LineReference",
    "PolylineReference",
    "ReferenceBounds",
    "ReferenceInputError",
    "ReferenceWarning",
    "SignalSpec",
    "Sinusoid",
    "UnicycleReference",
    "WaypointsReference",
    "check_limits",
    "planar_kinematics",
    "read_recording",
    "sampled_bounds",
]
