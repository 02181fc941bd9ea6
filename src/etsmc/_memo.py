"""Values kept per live object or per data: a frozen record computes the same value every time
it is asked, so what is derived from it once (a scenario's theory report, a reference's sampled
table) is kept while the record lives and dropped with it (:func:`per_object`); what is derived
from a record's data alone (a reference's fitted spline) is kept for any record with the same
data, a bounded number of them per process (:func:`by_data`)."""

from __future__ import annotations

import functools
import warnings
import weakref
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

T = TypeVar("T")
R = TypeVar("R")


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


class _Keyed(Generic[R]):
    """An argument of the cached function of :func:`by_data`: compared and hashed by ``key``
    alone, so that ``value`` (the record) is what is computed from, not what is looked up; the
    cache keeps the argument, so ``value`` is let go once computed from."""

    __slots__ = ("key", "value")

    def __init__(self, key: Hashable, value: R | None) -> None:
        self.key, self.value = key, value

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Keyed) and self.key == other.key


def by_data(compute: Callable[[R], T], maxsize: int) -> Callable[[Hashable, R], T]:
    """``compute`` cached by a key of its argument's data: the returned ``cached(key, record)``
    is ``compute(record)`` the first time ``key`` is seen and the same object afterwards, for the
    ``maxsize`` keys used last in this process (:func:`functools.lru_cache`; ``cached.cache_info``
    and ``cached.cache_clear`` are its). ``key`` must determine the result (the record's
    validated data, plus the contents of any file it reads); the caller must not alter what it
    is handed (make its arrays read-only before returning them from ``compute``).

    An exception is not kept (the next call computes again). The warnings ``compute`` issued are
    kept with its value and issued again on every call, hit or miss, so a cached record warns as
    a fresh one does.
    """

    @functools.lru_cache(maxsize=maxsize)
    def cached(arg: _Keyed[R]) -> tuple[T, tuple[warnings.WarningMessage, ...]]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = compute(arg.value)
        return value, tuple(caught)

    def call(key: Hashable, record: R) -> T:
        arg = _Keyed(key, record)
        try:
            value, said = cached(arg)
        finally:
            arg.value = None  # kept as the cache's key: not the record (nor a file's bytes)
        for w in said:  # under the caller's filters, as if issued now
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return value

    call.cache_info = cached.cache_info  # type: ignore[attr-defined]
    call.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
    return call
