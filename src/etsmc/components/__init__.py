"""The component registry: every controller, observer, trigger, sensor, actuator, plant and
reference kind, in one place, with one contract (:mod:`etsmc.components.contract`).

``register(cls)`` adds a kind (a decorator), ``get(role, kind)`` returns it, ``kinds(role)`` lists
a role's kinds. The shipped kinds register themselves when their role's package is imported
(``etsmc.controllers``, ``etsmc.observers``, ...: every module of the package is imported, so a
new kind is one new file); installed packages add kinds through the entry-point group
:data:`ENTRY_POINT_GROUP` (``[project.entry-points."etsmc.components"]`` in their
``pyproject.toml``, each value a module or a ``module:Class``), loaded the first time a role's
kinds are asked for. Everything that lists kinds is a view of this registry: the scenario schema's
unions (:mod:`etsmc.config`), ``etsmc schema``, the docs' scenario reference, the compiled
dispatch (:mod:`etsmc.components.generate`), ``etsmc check``'s rows and the benchmark's entries.

A plug-in that cannot be imported or registered does not stop the shipped kinds: the failure is
kept (:func:`broken`) and reported in one line when a scenario asks for one of its kinds.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
from collections.abc import Callable
from importlib import metadata
from typing import TypeVar

ROLES = ("controller", "observer", "trigger", "sensor", "actuator", "plant", "reference")
"""The roles of the loop, in the order of a scenario file."""
PACKAGES = {"controller": "etsmc.controllers", "observer": "etsmc.observers",
            "trigger": "etsmc.triggers", "sensor": "etsmc.sensors", "actuator": "etsmc.actuators",
            "plant": "etsmc.plants", "reference": "etsmc.references"}
"""The package of each role's shipped kinds."""
DEFAULTS = {"controller": "proposed", "observer": "adaptive", "trigger": "every_step",
            "sensor": "ideal", "actuator": "ideal", "plant": "kinematic", "reference": "unicycle"}
"""The kind a scenario section without ``kind`` gets: the article's component."""
ENTRY_POINT_GROUP = "etsmc.components"

C = TypeVar("C", bound=type)

_KINDS: dict[str, dict[str, type]] = {role: {} for role in ROLES}
_ORIGIN: dict[tuple[str, str], str] = {}
"""Where each kind was registered from (a module, or an entry point's name)."""
_BROKEN: dict[str, str] = {}
"""Entry points that failed to load: name -> one-line reason."""
_STATE = {"shipped": False, "plugins": False, "loading": False}
_HOOKS: list[Callable[[], None]] = []
"""What to redo when a kind is registered after the registry was read (the scenario schema, the
dispatch tables, the compiled loop): :func:`on_change`."""


def on_change(hook: Callable[[], None]) -> None:
    """Call ``hook()`` whenever a kind is registered once the registry has been read (a script
    that registers its own controller after importing etsmc)."""
    _HOOKS.append(hook)


class ComponentError(ValueError):
    """A component that cannot be registered or used; one line naming the plug-in, the kind and
    the problem."""


def register(cls: C | None = None, *, replace: bool = False) -> C | Callable[[C], C]:
    """Register the component class ``cls`` (usable as a decorator) under its ``role`` and
    ``kind`` (class attributes; ``kind`` is also the record's ``kind`` field default).

    Refuses, in one line, a class without a known role or a kind, and a kind registered twice
    (``replace=True`` lets a plug-in override one on purpose, for experiments)."""

    def add(c: C) -> C:
        role, kind = getattr(c, "role", None), getattr(c, "name", None)
        where = f"{c.__module__}.{c.__qualname__}"
        if role not in ROLES:
            raise ComponentError(f"{where}: role = {role!r} is not one of {', '.join(ROLES)}")
        if not isinstance(kind, str) or not kind.isidentifier():
            raise ComponentError(f"{where}: the kind (class attribute name) must be an "
                                 f"identifier, got {kind!r}")
        old = _KINDS[role].get(kind)
        if old is not None and old is not c and not replace:
            raise ComponentError(f"{where}: {role} kind {kind!r} is registered already (by "
                                 f"{_ORIGIN[(role, kind)]}); choose another kind")
        _KINDS[role][kind] = c
        _ORIGIN[(role, kind)] = where
        if _STATE["plugins"] and old is not c:  # the registry was read already: views follow
            for hook in _HOOKS:
                hook()
        return c

    return add(cls) if cls is not None else add


def _shipped() -> None:
    """Import every module of each role's package: the shipped kinds register themselves."""
    if _STATE["shipped"]:
        return
    _STATE["shipped"] = True
    for package in PACKAGES.values():
        pkg = importlib.import_module(package)
        for info in pkgutil.iter_modules(pkg.__path__, package + "."):
            importlib.import_module(info.name)


def load_plugins() -> None:
    """Load the installed plug-ins (entry-point group :data:`ENTRY_POINT_GROUP`) once; a plug-in
    that fails is kept in :func:`broken`, the others and the shipped kinds are unaffected."""
    if _STATE["plugins"] or _STATE["loading"]:
        return
    _STATE["loading"] = True
    try:
        _load_listed()
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                obj = ep.load()
                if isinstance(obj, type):
                    register(obj)
            except Exception as exc:  # an entry point that does not import or register
                _broken(ep.name, f"plug-in {ep.name!r} ({ep.value})", exc)
    finally:
        _STATE["loading"] = False
        _STATE["plugins"] = True


PLUGINS_VARIABLE = "ETSMC_PLUGINS"
"""The environment variable naming more modules to load as plug-ins, without installing them:
module names or ``.py`` files, separated by ``os.pathsep`` (``:``; ``;`` on Windows). A module
registers its kinds with :func:`register` when imported, so ``ETSMC_PLUGINS=my_pd.py etsmc run
mine.toml`` runs a controller written in one file from the command line."""


def _load_listed() -> None:
    """Import the modules of :data:`PLUGINS_VARIABLE`; one that fails is kept in
    :func:`broken` under its name."""
    import importlib.util
    import os
    from pathlib import Path

    for item in filter(None, (x.strip() for x in os.environ.get(PLUGINS_VARIABLE, "").split(
            os.pathsep))):
        try:
            if item.endswith(".py"):
                path = Path(item).expanduser().resolve()
                spec = importlib.util.spec_from_file_location(path.stem, path)
                if spec is None or not path.is_file():
                    raise FileNotFoundError(f"no such file {path}")
                module = importlib.util.module_from_spec(spec)
                sys.modules.setdefault(path.stem, module)
                spec.loader.exec_module(module)
            else:
                importlib.import_module(item)
        except Exception as exc:
            _broken(item, f"{PLUGINS_VARIABLE} module {item!r}", exc)


def _broken(name: str, what: str, exc: Exception) -> None:
    """Keep in :func:`broken` why plug-in ``name`` (``what``: how a message names it) failed:
    a kind it could not register, or the first line of the error it raised on import."""
    if isinstance(exc, ComponentError):
        _BROKEN[name] = f"{what}: {exc}"
        return
    first = str(exc).splitlines()[0] if str(exc) else ""
    _BROKEN[name] = f"{what} does not import: {type(exc).__name__}: {first}"


def kinds(role: str) -> dict[str, type]:
    """Every registered kind of ``role``: ``{kind: class}``, the shipped ones first."""
    if role not in ROLES:
        raise ComponentError(f"role {role!r} is not one of {', '.join(ROLES)}")
    _shipped()
    load_plugins()
    return dict(_KINDS[role])


def get(role: str, kind: str) -> type:
    """The class of ``role`` kind ``kind``; a one-line :class:`ComponentError` naming the kinds
    there are (and a broken plug-in that might have provided it)."""
    found = kinds(role).get(kind)
    if found is None:
        hint = "".join(f"; {msg}" for msg in _BROKEN.values())
        raise ComponentError(f"{role} kind {kind!r} is not registered; registered: "
                             f"{', '.join(kinds(role))}{hint}")
    return found


def origin(role: str, kind: str) -> str:
    """Where ``role`` kind ``kind`` was registered from (``module.Class``)."""
    kinds(role)
    return _ORIGIN[(role, kind)]


def broken() -> dict[str, str]:
    """The plug-ins that failed to load: ``{entry-point name: one-line reason}``."""
    load_plugins()
    return dict(_BROKEN)


def check_component(cls, instance=None) -> None:
    """Check a component class against the contract of its role
    (:func:`etsmc.components.check.check_component`): a one-line :class:`ComponentError` on the
    first defect."""
    from etsmc.components.check import check_component as check

    check(cls, instance)


def role_of(component) -> str:
    """The role of a component record or class."""
    role = getattr(component, "role", None)
    if role not in ROLES:
        raise ComponentError(f"{type(component).__name__}: not a component (no role)")
    return role


__all__ = ["DEFAULTS", "ENTRY_POINT_GROUP", "PACKAGES", "ROLES", "ComponentError", "broken",
           "check_component", "get", "kinds", "load_plugins", "on_change", "origin", "register",
           "role_of"]
