"""The compiled engine: :func:`etsmc.engine.run_loop` compiled once by numba.

The component kernels of the contracts (controller ``compute`` / ``surface``, observer
``estimate`` / ``commit``, trigger ``check``) have one signature per role, so they are passed
to the compiled loop as first-class function values of that signature: the loop is compiled
once (and cached on disk) for every controller / observer / trigger combination, and each
component kernel once per role. Typed versions are made from the very same Python functions as
the reference engine uses (``kernel.py_func``); no second copy of any equation exists.
"""

from __future__ import annotations

from functools import cache

from etsmc._kernel import JIT, python_function

if JIT:
    import numba
    from numba import boolean, float64, int64, types

    A1 = float64[:]
    A2 = float64[:, :]
    B1 = boolean[:]
    T2 = types.UniTuple(float64, 2)
    T3 = types.UniTuple(float64, 3)
    CONTROLLER_COMPUTE = types.Tuple((T2, T2, A1))(A1, A1, float64, float64, T3, A1, T2)
    CONTROLLER_SURFACE = T2(A1, A1, T3, A1)
    OBSERVER_ESTIMATE = types.Tuple((T2, T2))(A1, A1, float64, T3, A1, float64, A1)
    OBSERVER_COMMIT = A1(A1, A1, T2, float64)
    TRIGGER_CHECK = types.Tuple((boolean, A1))(A1, A1, float64, T3, T2, T3, T2, A1)
    ROLES = (CONTROLLER_COMPUTE, CONTROLLER_SURFACE, OBSERVER_ESTIMATE, OBSERVER_COMMIT,
             TRIGGER_CHECK)
    LOOP = types.UniTuple(int64, 2)(
        int64, float64, A1, A2, A1, A2, A2, A2, A2, A1, A1,
        types.FunctionType(CONTROLLER_COMPUTE), types.FunctionType(CONTROLLER_SURFACE), A1, A1,
        types.FunctionType(OBSERVER_ESTIMATE), types.FunctionType(OBSERVER_COMMIT), A1, A1,
        types.FunctionType(TRIGGER_CHECK), A1, A1,
        float64, int64, B1, A2, A2, A2, A2, A2, A2, A2, B1, B1, boolean)


def available() -> bool:
    """True when numba is installed and not disabled (``ETSMC_JIT=0``)."""
    return JIT


@cache
def typed(fn, role: int):
    """``fn`` compiled for the signature of its contract role (memoised, cached on disk)."""
    return numba.njit(ROLES[role], cache=True, error_model="numpy")(python_function(fn))


def typed_kernels(c_compute, c_surface, o_estimate, o_commit, t_check) -> tuple:
    """Typed first-class versions of one combination's kernels."""
    return tuple(typed(fn, i) for i, fn in
                 enumerate((c_compute, c_surface, o_estimate, o_commit, t_check)))


@cache
def loop():
    """:func:`etsmc.engine.run_loop` compiled for first-class component kernels."""
    from etsmc.engine import run_loop

    return numba.njit(LOOP, cache=True, error_model="numpy")(python_function(run_loop))


@cache
def specialized():
    """``(run_loop, batch_metrics)`` compiled for the component kernels passed in, one
    specialisation per controller / observer / trigger combination: the kernels are inlined,
    which makes the loop faster than :func:`loop`, but numba cannot cache a specialisation on
    function arguments across processes, so each process compiles the combinations it uses
    (about 2 s each). Used by Monte Carlo chunks and by ``engine="specialized"``."""
    from etsmc.engine import run_loop
    from etsmc.montecarlo import batch_metrics

    if not JIT:
        return python_function(run_loop), python_function(batch_metrics)
    opts = dict(cache=False, error_model="numpy", inline="never")
    return (numba.njit(**opts)(python_function(run_loop)),
            numba.njit(**opts)(python_function(batch_metrics)))
