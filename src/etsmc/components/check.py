"""``check_component``: does a component class meet the contract of
:mod:`etsmc.components.contract`? (Gymnasium's ``check_env``, for etsmc's components.)

The test suite runs it over every registered kind; a plug-in's author runs it over theirs::

    from etsmc.components import check_component
    check_component(MyController)          # raises ComponentError, one line, on a defect

What it checks, each with inputs designed so that a wrong component fails:

- the class: a known ``role``, a ``kind`` that is an identifier and the default of its ``kind``
  field, a frozen record that builds with its defaults;
- ``pack(ctx)`` and ``initial_state(ctx)``: 1-D ``float64`` arrays, the same on two calls, the
  packed parameters at least as long as the named ``layout``;
- each kernel of the role: it exists, takes the contract's arguments, returns the contract's
  shapes (finite for the designed inputs), leaves its inputs unchanged but the state it owns, and
  gives the same output twice; for a compiled component, the compiled kernel returns what its
  Python function returns;
- a designed input per role with an expected outcome: a controller's command on the reference
  with no error and no disturbance is finite; a trigger fed the very values it last sent, twice,
  answers ``False`` at least once unless it sends on a schedule; an observer's ``commit`` changes
  only its ``z_next``; a sensor without noise reads a pose; an actuator passes a zero command as
  zero; a plant at rest with no command and no disturbance stays where it is; a reference's
  positions follow its velocities (the unicycle model of Section 4).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from etsmc._kernel import python_function
from etsmc.components import ROLES, ComponentError
from etsmc.components.contract import KERNELS, Context, layout_shortfall

E0 = (0.3, -0.2, 0.1)
"""A posture error (m, m, rad), small enough that every controller is defined there."""
REF = np.array([1.0, 2.0, 0.4, 0.7, 0.6, 0.0, 0.0])
"""A reference row: the article's circle (v_r = 0.7 m/s, omega_r = 0.6 rad/s)."""
D_HAT = (0.05, -0.02)


def _fail(cls, problem: str):
    raise ComponentError(f"{cls.__module__}.{cls.__qualname__} "
                         f"({getattr(cls, 'role', '?')} kind {getattr(cls, 'name', '?')!r}): "
                         f"{problem}")


def _flat(v) -> np.ndarray:
    if isinstance(v, (tuple, list)):
        return np.concatenate([_flat(x) for x in v]) if v else np.zeros(0)
    return np.atleast_1d(np.asarray(v, dtype=float)).ravel()


def _array(cls, a, what: str) -> np.ndarray:
    if not (isinstance(a, np.ndarray) and a.ndim == 1 and a.dtype == np.float64):
        _fail(cls, f"{what} must be a 1-D float64 array, got "
                   f"{type(a).__name__}{getattr(a, 'shape', '')}")
    return a


def _context(record) -> Context:
    """The article's default scenario's context at the designed error (the record need not be
    registered to be checked)."""
    from etsmc.config import Scenario

    return Context.of(Scenario(), E0=np.array(E0), ref0=REF.copy())


def check_component(cls, instance=None) -> None:
    """Check ``cls`` (or ``instance``, a record of it) against the contract of its role (module
    docstring); a :class:`~etsmc.components.ComponentError` names the class, its kind and the
    first problem found."""
    role = getattr(cls, "role", None)
    if role not in ROLES:
        _fail(cls, f"role must be one of {', '.join(ROLES)}")
    name = getattr(cls, "name", None)
    if not (isinstance(name, str) and name.isidentifier()):
        _fail(cls, f"the class attribute name (the kind) must be an identifier, got {name!r}")
    try:
        record = instance if instance is not None else cls()
    except Exception as exc:
        _fail(cls, f"does not build with its defaults: {exc}")
    if getattr(record, "kind", None) != name:
        _fail(cls, f"its kind field must default to {name!r}, got {getattr(record, 'kind', None)!r}")
    try:  # a frozen record refuses assignment
        setattr(record, "kind", name)  # noqa: B010
    except (dataclasses.FrozenInstanceError, AttributeError, TypeError, ValueError):
        pass
    else:
        _fail(cls, "its record must be frozen (a frozen pydantic dataclass)")
    if role == "reference":
        _reference(cls, record)
        return
    ctx = _context(record)
    p = _array(cls, record.pack(ctx), "pack(ctx)")
    if not np.array_equal(p, record.pack(ctx), equal_nan=True):
        _fail(cls, "pack(ctx) gives another array on a second call")
    short = layout_shortfall(cls, p)
    if short:
        _fail(cls, short)
    x0 = _array(cls, record.initial_state(ctx), "initial_state(ctx)")
    if role == "plant" and getattr(cls, "stepped", False):
        if not callable(getattr(record, "build", None)):
            _fail(cls, "a plant stepped from Python needs build(scenario)")
        return
    for attr in KERNELS[role]:
        if not callable(getattr(cls, attr, None)):
            _fail(cls, f"a {role} needs the kernel {attr} (static method)")
    globals()[f"_{role}"](cls, record, ctx, p, x0)


def _same_twice(cls, fn, args, state: int | None, what: str):
    """Call ``fn`` twice on copies; the output and the owned state agree; inputs but the state
    unchanged."""
    outs, states = [], []
    for _ in range(2):
        copies = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
        outs.append(fn(*copies))
        for i, (a, c) in enumerate(zip(args, copies, strict=True)):
            if isinstance(a, np.ndarray) and i != state and not np.array_equal(a, c,
                                                                            equal_nan=True):
                _fail(cls, f"{what} changed its input argument {i}, which it does not own")
        states.append(copies[state].copy() if state is not None else None)
    if not np.array_equal(_flat(outs[0]), _flat(outs[1]), equal_nan=True) or (
            state is not None and not np.array_equal(states[0], states[1], equal_nan=True)):
        _fail(cls, f"{what} is not deterministic: two calls on the same inputs differ")
    return outs[0]


def _compiled_agrees(cls, attr: str, args, state: int | None) -> None:
    fn = getattr(cls, attr)
    if not hasattr(fn, "py_func") or not getattr(cls, "compiled", True):
        return
    a = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    b = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    got, want = _flat(fn(*a)), _flat(python_function(fn)(*b))
    if got.shape != want.shape or not np.allclose(got, want, rtol=1e-12, atol=1e-14,
                                                  equal_nan=True):
        _fail(cls, f"its compiled {attr} returns {got.tolist()}, its Python function "
                   f"{want.tolist()}")


def _finite(cls, values, what: str) -> None:
    v = _flat(values)
    if not np.all(np.isfinite(v)):
        _fail(cls, f"{what} is not finite on the designed input: {v.tolist()}")


def _pair(cls, v, what: str) -> None:
    if not (isinstance(v, tuple) and len(v) == 2):
        _fail(cls, f"{what} must be a 2-tuple, got {v!r}")


def _controller(cls, record, ctx, p, x0) -> None:
    compute, surface = python_function(cls.compute), python_function(cls.surface)
    out = _same_twice(cls, compute, (p, x0, 0.5, 0.01, E0, REF, D_HAT), 1, "compute")
    if not (isinstance(out, tuple) and len(out) == 3):
        _fail(cls, f"compute must return (V, s, x), got {type(out).__name__}")
    V, s, _ = out
    _pair(cls, V, "compute's command V")
    _pair(cls, s, "compute's sliding variable s")
    _finite(cls, V, "compute's command")
    s2 = _same_twice(cls, surface, (p, x0, E0, REF), None, "surface")
    _pair(cls, s2, "surface")
    on_ref = compute(p, x0.copy(), 0.0, 0.0, (0.0, 0.0, 0.0), REF, (0.0, 0.0))[0]
    _finite(cls, on_ref, "the command on the reference (no error, no disturbance)")
    _compiled_agrees(cls, "compute", (p, x0, 0.5, 0.01, E0, REF, D_HAT), 1)


def _observer(cls, record, ctx, p, z0) -> None:
    estimate, commit = python_function(cls.estimate), python_function(cls.commit)
    z_next = np.empty_like(z0)
    out = _same_twice(cls, estimate, (p, z0, 0.5, E0, REF, 0.01, z_next), 6, "estimate")
    if not (isinstance(out, tuple) and len(out) == 2):
        _fail(cls, f"estimate must return (d_hat, r), got {type(out).__name__}")
    d_hat, r = out
    _pair(cls, d_hat, "estimate's d_hat")
    _pair(cls, r, "estimate's gains r")
    _finite(cls, d_hat, "estimate's d_hat")
    prepared = np.empty_like(z0)
    estimate(p, z0.copy(), 0.5, E0, REF, 0.01, prepared)
    before = prepared.copy()
    back = commit(p, prepared, (0.4, 0.1), 0.01)
    if back is not prepared and not (isinstance(back, np.ndarray) and back.base is prepared):
        _fail(cls, "commit must complete z_next in place and return it")
    if prepared.size and not np.all(np.isfinite(prepared)):
        _fail(cls, f"commit left a non-finite state: {prepared.tolist()}")
    zero = before.copy()
    commit(p, zero, (0.0, 0.0), 0.01)
    if not np.array_equal(zero, before):
        _fail(cls, "commit changed the prepared step for a zero command (its term must be "
                   "linear in the command)")
    _compiled_agrees(cls, "estimate", (p, z0, 0.5, E0, REF, 0.01, np.empty_like(z0)), 6)


def _trigger(cls, record, ctx, p, w0) -> None:
    check = python_function(cls.check)
    out = _same_twice(cls, check, (p, w0, 0.5, E0, D_HAT, E0, D_HAT, REF), 1, "check")
    if not (isinstance(out, tuple) and len(out) == 2 and isinstance(bool(out[0]), bool)):
        _fail(cls, f"check must return (event, w), got {out!r}")
    w = w0.copy()
    answers = [bool(check(p, w, 0.01 * k, E0, D_HAT, E0, D_HAT, REF)[0]) for k in (1, 2)]
    if all(answers) and not getattr(cls, "scheduled", False):
        _fail(cls, "check sends a sample when the error and the estimate are exactly the values "
                   "last sent, twice (a threshold rule must not; a rule that sends on a schedule "
                   "says so: scheduled = True)")
    _compiled_agrees(cls, "check", (p, w0, 0.5, E0, D_HAT, E0, D_HAT, REF), 1)


def _sensor(cls, record, ctx, p, w0) -> None:
    measure = python_function(cls.measure)
    q = (1.0, 2.0, 0.3)
    out = _same_twice(cls, measure, (p, w0, 0, q, (0.0, 0.0, 0.0)), 1, "measure")
    if len(_flat(out)) != 3:
        _fail(cls, f"measure must return a pose (x, y, theta), got {out!r}")
    _finite(cls, out, "the measured pose")
    table = record.noise_table(5, 0)
    if not (isinstance(table, np.ndarray) and table.ndim == 2 and table.shape[1] == 3
            and table.shape[0] in (1, 5)):
        _fail(cls, f"noise_table(n, seed) must be (n, 3) draws or one row of zeros, got shape "
                   f"{getattr(table, 'shape', None)}")
    _compiled_agrees(cls, "measure", (p, w0, 0, q, (0.0, 0.0, 0.0)), 1)


def _actuator(cls, record, ctx, p, w0) -> None:
    apply = python_function(cls.apply)
    out = _same_twice(cls, apply, (p, w0, 0.0, (0.0, 0.0), 0.01), 1, "apply")
    _pair(cls, out, "apply's applied command")
    if any(abs(v) > 1e-12 for v in out):
        _fail(cls, f"apply turned a zero command into {out!r} at t = 0")
    if len(p) < 1:
        _fail(cls, "its packed parameters must start with the observer_sees code "
                   "(etsmc.components.contract.ACTUATOR)")
    _compiled_agrees(cls, "apply", (p, w0, 0.0, (0.3, 0.2), 0.01), 1)


def _plant(cls, record, ctx, p, x0) -> None:
    from etsmc.integrators import RK4

    step = python_function(cls.step)
    size = getattr(cls, "state_size", None)
    if size is not None and len(x0) != size:
        _fail(cls, f"initial_state has {len(x0)} values, its state_size says {size}")
    if len(x0) < 3:
        _fail(cls, "its state must start with the pose (x, y, theta)")
    dist = np.zeros((2, 2, len(RK4.c)))
    x = x0.copy()
    step(p, x, (0.0, 0.0), 0.01, RK4.a, RK4.b, dist, 0, np.empty((len(RK4.b), 5)))
    if not np.all(np.isfinite(x)):
        _fail(cls, f"a step left a non-finite state: {x.tolist()}")
    if ctx.velocity0 == (0.0, 0.0) and not np.allclose(x[:3], x0[:3], atol=1e-12):
        _fail(cls, f"a robot at rest with no command and no disturbance moved: {x0[:3].tolist()} "
                   f"-> {x[:3].tolist()}")
    x = x0.copy()
    step(p, x, (0.5, 0.0), 0.01, RK4.a, RK4.b, dist, 0, np.empty((len(RK4.b), 5)))
    if np.allclose(x[:3], x0[:3]):
        _fail(cls, "the state does not change under a command (step must update x in place)")


def _reference(cls, record) -> None:
    t = np.linspace(0.0, 2.0, 2001)
    try:
        s = record.sample(t)
    except Exception as exc:
        _fail(cls, f"sample(t) fails with its defaults: {exc}")
    if not (isinstance(s, np.ndarray) and s.shape == (len(t), 7)):
        _fail(cls, f"sample(t) must be (len(t), 7) (REF_COLUMNS), got {getattr(s, 'shape', s)}")
    if not np.all(np.isfinite(s)):
        _fail(cls, "sample(t) is not finite")
    h = t[1] - t[0]
    xd = np.gradient(s[:, 0], h)[5:-5]
    want = (s[:, 3] * np.cos(s[:, 2]))[5:-5]
    if not np.allclose(xd, want, atol=1e-3 * (1 + np.max(np.abs(want)))):
        _fail(cls, "its x_r' is not v_r cos(theta_r) (the unicycle model of Section 4)")
    for attr in ("end_time", "check_horizon", "bounds"):
        if not hasattr(record, attr):
            _fail(cls, f"a reference needs {attr}")
    if not (isinstance(record.end_time, float) and (record.end_time > 0 or
                                                     math.isinf(record.end_time))):
        _fail(cls, f"end_time must be a positive float (inf for no end), got {record.end_time!r}")


__all__ = ["check_component"]
