"""Kernel codes: how the loop reaches the kernels of every registered component.

Each dispatch function of :data:`SIGNATURES` (``controller_compute``, ``observer_estimate``, ...)
takes a kernel's *code* and that kernel's arguments. A code is the kernel's index in its role's
table (:func:`table`): the kernels of the registered kinds (:mod:`etsmc.components`), each once,
in the registry's order. Two drivers run the loop of :mod:`etsmc.engine` through them:

- the **compiled** driver, where the dispatch functions are generated as ``if`` chains over the
  tables' compiled kernels (:mod:`etsmc.components.generate`), so that numba inlines every
  component kernel into the loop, compiled once per registry and cached on disk;
- the **Python** driver, the very same loop run by Python through the functions of this module,
  which call the kernels' plain Python functions from the tables: components written in plain
  Python run there (slowly), and so does the reference engine.
"""

from __future__ import annotations

import functools

from etsmc._kernel import python_function
from etsmc.components.contract import layout

SIGNATURES: dict[str, tuple[str, str, str, bool]] = {
    "controller_compute": ("controller", "compute", "p, x, t, dt, E, ref, d_hat", True),
    "controller_surface": ("controller", "surface", "p, x, E, ref", True),
    "observer_estimate": ("observer", "estimate", "p, z, t, E, ref, dt, out", True),
    "observer_commit": ("observer", "commit", "p, z_next, V, dt", True),
    "trigger_check": ("trigger", "check", "p, w, t, E, d_hat, E_sent, d_sent, ref", True),
    "sensor_measure": ("sensor", "measure", "p, w, k, q, noise", True),
    "actuator_apply": ("actuator", "apply", "p, w, t, V, dt", True),
    "plant_step": ("plant", "step", "p, x, V, dt, a, b, dist, k, scratch", False),
}
"""Each dispatch function: ``(role, kernel attribute, the kernel's arguments, whether it returns
a value)`` (the kernels' contract, :mod:`etsmc.components.contract`)."""
CODE_ORDER = tuple(SIGNATURES)
"""The order of the codes in :func:`codes` and ``Loop.kernel_codes()``."""
KC = layout("Codes", *SIGNATURES)
"""The offset of each dispatch function's code in the codes array (``kc[KC.trigger_check]``)."""


def table(role: str, attr: str) -> tuple:
    """The kernels ``attr`` of the registered kinds of ``role``, each once, in the registry's
    order (a plant stepped from Python has no ``step`` kernel)."""
    from etsmc.components import kinds

    classes = tuple(kinds(role).values())
    hit = _TABLES.get((role, attr))
    if hit is not None and hit[0] == classes:  # the registry as it was: the same table
        return hit[1]
    found: list = []
    for cls in classes:
        fn = getattr(cls, attr, None)
        if fn is not None and not getattr(cls, "stepped", False) \
                and not any(fn is k for k in found):
            found.append(fn)
    _TABLES[(role, attr)] = (classes, tuple(found))
    return _TABLES[(role, attr)][1]


_TABLES: dict[tuple[str, str], tuple[tuple, tuple]] = {}
"""The last table of each ``(role, attr)`` with the registered classes it was made from."""


def tables() -> dict[str, tuple]:
    """The table of every dispatch function (:data:`SIGNATURES`)."""
    return {name: table(role, attr) for name, (role, attr, _, _) in SIGNATURES.items()}


def codes(controller, observer, trigger, sensor, actuator, plant=None) -> tuple[int, ...]:
    """The codes (:data:`CODE_ORDER`) of one combination's kernels; ``-1`` for a stage that
    passes its input through (``passthrough``: the ideal sensor and actuator, whose kernel the
    loop skips) and for the step of a plant stepped from Python (MuJoCo's)."""
    comps = {"controller": controller, "observer": observer, "trigger": trigger,
             "sensor": sensor, "actuator": actuator, "plant": plant}
    found = []
    for role, attr, _, _ in SIGNATURES.values():
        fn = getattr(comps[role], attr, None)
        if getattr(comps[role], "passthrough", False) or (
                role == "plant" and (fn is None or getattr(comps[role], "stepped", False))):
            found.append(-1)  # a stage that passes its input through; a plant stepped from Python
            continue
        hits = [i for i, k in enumerate(table(role, attr)) if k is fn]
        if not hits:
            raise ValueError(f"{role} {getattr(comps[role], 'kind', comps[role])!r}: its {attr} "
                             "kernel is not that of a registered kind (register the class: "
                             "etsmc.components.register)")
        found.append(hits[0])
    return tuple(found)


def compiled(*components) -> bool:
    """Whether every component's kernels can run in the compiled loop (``compiled`` is not
    false; a plant stepped from Python is driven by :func:`etsmc.engine.run_stepped`)."""
    return all(getattr(c, "compiled", True) for c in components if c is not None)


@functools.cache
def _python_table(name: str) -> tuple:
    """The plain Python functions of a dispatch function's table (the Python driver's)."""
    role, attr, _, _ = SIGNATURES[name]
    return tuple(python_function(k) for k in table(role, attr))


def _python_dispatch(name: str):
    def dispatch(code, *args):
        return _python_table(name)[code](*args)

    role, attr, args, _ = SIGNATURES[name]
    dispatch.__name__ = dispatch.__qualname__ = name
    dispatch.__doc__ = (f"The {role}'s ``{attr}({args})`` of code ``code``, in Python (the Python "
                        "driver; the compiled driver's is generated).")
    return dispatch


globals().update({name: _python_dispatch(name) for name in SIGNATURES})


def reset() -> None:
    """Forget the tables (after a kind is registered while running, as a test does)."""
    _python_table.cache_clear()


__all__ = ["CODE_ORDER", "KC", "SIGNATURES", "codes", "compiled", "reset", "table", "tables",
           *SIGNATURES]
