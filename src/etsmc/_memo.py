"""Values kept per live object: a frozen record computes the same value every time it is asked,
so what is derived from it once (a scenario's theory report, a reference's sampled table) is
kept while the record lives and dropped with it."""

from __future__ import annotations

import weakref
from collections.abc import Callable, Hashable
from typing import TypeVar

T = TypeVar("T")


def per_object(store: dict, obj: object, key: tuple[Hashable, ...],
               compute: Callable[[], T]) -> T:
    """``compute()`` once per live ``obj`` and ``key``, kept in ``store`` under ``(id(obj),
    *key)`` with a weak reference to ``obj`` (the entry goes when ``obj`` does; an object that
    takes no weak reference is not kept)."""
    k = (id(obj), *key)
    hit = store.get(k)
    if hit is not None and hit[0]() is obj:
        return hit[1]
    value = compute()
    try:
        ref = weakref.ref(obj, lambda _, k=k: store.pop(k, None))
    except TypeError:
        return value
    store[k] = (ref, value)
    return value
