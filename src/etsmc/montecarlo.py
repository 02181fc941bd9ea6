"""Monte Carlo studies: many runs of one scenario with sampled inputs.

The scenario's ``[montecarlo]`` section says what varies (:class:`etsmc.config.Variation`) and
what counts as a success. Run ``i`` draws its inputs from ``numpy.random.default_rng([seed, i])``,
so its numbers depend only on the seed and its index: the same on any machine, with any number
of workers, in any chunking, interrupted or not.

Runs are grouped in chunks. A chunk is simulated by one call of the compiled
:func:`batch_metrics` (the engine's :func:`etsmc.engine.run_loop`, the same kernels, with the
metrics computed in compiled code so that no trajectory is kept) and written to
``DIR/chunks/chunk_NNNNN.csv`` atomically as soon as it completes; ``--resume`` skips the chunks
already written. Chunks run in local processes (default) or on a Dask cluster.
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from functools import lru_cache
from pathlib import Path

import numpy as np

from etsmc._kernel import template
from etsmc.config import RANDOM_KEYS, Scenario, format_validation_error
from etsmc.engine import drivers, run_loop, work_arrays
from etsmc.metrics import METRICS, M
from etsmc.metrics import axis_name as metric_axis
from etsmc.metrics.kernels import run_metrics_k
from etsmc.randomness import run_seed
from etsmc.result import write_json_atomic, write_text_atomic
from etsmc.signals import sample_stages

OUTCOMES = ("status", "success", *(m.key for m in METRICS))
"""Per-run outcome columns (after ``run`` and the varied inputs): the status, the success and
every metric of :data:`etsmc.metrics.METRICS` (what a single run's ``metrics.json`` has).
``status``: 0 ok, 1 non-finite, 2 error bound exceeded, 3 singular controller
(:mod:`etsmc.engine` codes), 4 degraded (:data:`STATUS_DEGRADED`)."""
COL_STATUS, COL_SUCCESS, COL_METRICS = 0, 1, 2
"""Offsets of the outcome columns: the status, the success, then the metric row."""
STATUS_NAMES = {0: "ok", 1: "diverged (non-finite)", 2: "diverged (max_error)", 3: "singular",
                4: "degraded"}
STATUS_DEGRADED = 4
"""A run that finished but that :func:`etsmc.checks.judge` finds broken down (tracking outside
Remark 8's set or not converging, an estimate far outside the disturbance bound, a runaway
adaptive gain), as ``etsmc run`` would call it ``degraded``; never a success."""
FINISHED = (0, STATUS_DEGRADED)
"""Statuses of the runs that reached their end (ok, degraded): their numbers are defined."""
SUMMARY_KEYS = ("settling_time_x", "settling_time_y", "iae_x", "iae_y", "iae_theta", "energy",
                "energy_applied", "transmissions", "time_saturated", "position_error")
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


class MonteCarloError(ValueError):
    """A Monte Carlo request that cannot be carried out (one-line message)."""


# --------------------------------------------------------------------------- sampling

def _get(node, keys):
    for k in keys:
        node = node[int(k)] if isinstance(node, (list, tuple)) else node[k]
    return node


def _with(node, keys, value):
    """A copy of ``node`` with the item at ``keys`` replaced by ``value``; only the containers on
    that path are copied (the rest is shared with ``node``, which is left unchanged)."""
    if not keys:
        return value
    key = int(keys[0]) if isinstance(node, list) else keys[0]
    out = list(node) if isinstance(node, list) else dict(node)
    out[key] = _with(node[key], keys[1:], value)
    return out


def _listify(obj):
    """A deep copy of plain data with tuples turned into lists (so that items can be set)."""
    if isinstance(obj, dict):
        return {k: _listify(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_listify(v) for v in obj]
    return obj


SEED_COLUMN = "simulation.seed"
"""The input column of a run's own seed (:func:`etsmc.randomness.run_seed`)."""


def seeds_per_run(scenario: Scenario) -> bool:
    """Whether a study gives every run a seed of its own (:mod:`etsmc.randomness`): the scenario
    has a random stage, or varies one, and does not ask for ``common_noise``."""
    mc = scenario.montecarlo
    return not mc.common_noise and (scenario.random or any(
        v.key.startswith(RANDOM_KEYS) for v in mc.vary))


def input_columns(scenario: Scenario) -> list[str]:
    """Names of the sampled inputs, in drawing order; the run's seed last
    (:data:`SEED_COLUMN`, when :func:`seeds_per_run`)."""
    cols = []
    for v in scenario.montecarlo.vary:
        if v.dist == "disc_pose":
            cols += [f"{v.key}.x", f"{v.key}.y", f"{v.key}.theta"]
        else:
            cols.append(v.key)
    return cols + ([SEED_COLUMN] if seeds_per_run(scenario) else [])


def _nominals(scenario: Scenario, base: dict) -> list[float | None]:
    """The nominal value at each variation's key (``None`` for a ``disc_pose``)."""
    return [None if v.dist == "disc_pose" else _get(base, v.key.split("."))
            for v in scenario.montecarlo.vary]


def _draw(scenario: Scenario, base: dict, run: int, seed: int,
          start: tuple[float, float] | None = None,
          nominals: list[float | None] | None = None) -> list[float]:
    """The sampled input values of run ``run``, in :func:`input_columns` order (a ``disc_pose``
    gives three); ``start`` is the reference's initial position and ``nominals`` the values of
    :func:`_nominals` (each computed when ``None``)."""
    rng = np.random.default_rng([seed, run])
    values: list[float] = []
    if nominals is None:
        nominals = _nominals(scenario, base)
    for v, nominal in zip(scenario.montecarlo.vary, nominals, strict=True):
        if v.dist == "disc_pose":
            if start is None:
                start = _start(scenario)
            x0, y0 = start
            r = v.radius * math.sqrt(rng.random())
            phi = 2.0 * math.pi * rng.random()
            values += [x0 + r * math.cos(phi), y0 + r * math.sin(phi),
                       float(rng.uniform(v.low, v.high))]
            continue
        if v.dist == "uniform":
            draw = rng.uniform(v.low, v.high)
        elif v.dist == "normal" and v.low is None and v.high is None:
            draw = rng.normal(v.mean, v.std)
        elif v.dist == "normal":  # truncated to [low, high]: inverse-CDF sampling
            draw = v.truncated_normal(rng.random())
        else:
            draw = math.exp(rng.uniform(math.log(v.low), math.log(v.high)))
        value = draw if v.mode == "set" else (nominal * draw if v.mode == "scale"
                                              else nominal + draw)
        values.append(float(value))
    return values


def _start(scenario: Scenario) -> tuple[float, float]:
    """The reference's initial position (the centre of a ``disc_pose``)."""
    x0, y0 = (float(c) for c in scenario.reference.sample(np.array([0.0]))[0, :2])
    return x0, y0


def _apply(scenario: Scenario, base: dict, values: list[float]) -> dict:
    """``base`` with the sampled ``values`` set at their keys (``base`` is not modified)."""
    data, i = base, 0
    for v in scenario.montecarlo.vary:
        keys = v.key.split(".")
        if v.dist == "disc_pose":
            data = _with(data, keys, list(values[i:i + 3]))
            i += 3
        else:
            data = _with(data, keys, values[i])
            i += 1
    return data


def sample(scenario: Scenario, base: dict, run: int, seed: int) -> tuple[dict, list]:
    """The scenario dictionary of run ``run`` (with its own ``simulation.seed`` when
    :func:`seeds_per_run`) and its input values, in :func:`input_columns` order (``base``, the
    scenario's plain data, is not modified)."""
    values = _draw(scenario, base, run, seed)
    data = _apply(scenario, base, values)
    if seeds_per_run(scenario):
        own = run_seed(seed, run)
        return _with(data, ["simulation", "seed"], own), [*values, own]
    return data, values


def check_variations(scenario: Scenario, source: str = "scenario") -> None:
    """Refuse a study whose variations could leave a valid scenario, before any run.

    Each key's own range was checked over the whole support of its distribution when the
    scenario was validated (:class:`etsmc.config.Variation`); here every variation is set, alone,
    to each end of its support and the scenario re-validated (conditions between keys), and the
    first two runs' draws are validated together.
    """
    from pydantic import ValidationError


    if not scenario.montecarlo.vary:
        raise MonteCarloError(f"{source}: [montecarlo] has no 'vary' entries: nothing to sample")
    base = _listify(scenario.model_dump(mode="json"))
    trials = []
    for i, v in enumerate(scenario.montecarlo.vary):
        if v.dist == "disc_pose":
            continue
        keys = v.key.split(".")
        for end in v.support(float(_get(base, keys))):
            if math.isfinite(end):
                trials.append((f"montecarlo.vary.{i}.key = {v.key!r} at {end!r}",
                               _with(base, keys, end)))
    trials += [(f"the draws of run {run}", sample(scenario, base, run, 0)[0]) for run in (0, 1)]
    for what, data in trials:
        try:
            Scenario.model_validate(data)
        except ValidationError as exc:
            raise MonteCarloError(f"{source}: {what}: the sampled scenario is invalid: "
                                  f"{format_validation_error(exc)}") from None


class MonteCarloInterrupted(MonteCarloError):
    """The study was interrupted (Ctrl-C); the chunks already written are kept."""


# --------------------------------------------------------------------------- compiled batch

@template(inline=False)
def batch_metrics(n, dt, ref, xp0s, d_offs, d_amps, d_freqs, d_phases, ta, tb, tc, kernel_codes,
                  pps, pss, ws0s, noises, pcs, x0s, pos, z0s, pts, w0s, pas, wa0s, max_error,
                  delay, losts, mp, out):
    """Run every row of the per-run arrays through :func:`etsmc.engine.run_loop`; write outcomes
    to ``out``.

    Per run ``r``: the plant's initial state ``xp0s[r]`` and parameters ``pps[r]``, the sensor's
    parameters, memory and draws (``pss``, ``ws0s``, ``noises``), the controller's, observer's,
    trigger's and actuator's parameters and initial states, the channel's losses. ``out[r]``
    follows :data:`OUTCOMES`: the engine's status code, then (``success`` is filled by the
    caller) every metric of the run's logs by :func:`etsmc.metrics.kernels.run_metrics_k` with
    the packed metric parameters ``mp``. The logs and the disturbance table are allocated once
    and reused, so memory does not grow with the number of runs.
    """
    dist = np.empty((2, n, tc.shape[0]))
    xp = np.empty_like(xp0s[0])
    x, z, w = np.empty_like(x0s[0]), np.empty_like(z0s[0]), np.empty_like(w0s[0])
    ws, wa = np.empty_like(ws0s[0]), np.empty_like(wa0s[0])
    z_next, pend, pend_flag, k_scratch = work_arrays(delay, z, tb.shape[0])
    q_log = np.empty((n, 3))
    E_log = np.empty((n, 3))
    Em_log = np.empty((n, 3))
    V_log = np.empty((n, 2))
    Va_log = np.empty((n, 2))
    s_log = np.empty((n, 2))
    d_log = np.empty((n, 2))
    dh_log = np.empty((n, 2))
    r_log = np.empty((n, 2))
    ev_log = np.zeros(n, dtype=np.bool_)
    lost_log = np.zeros(n, dtype=np.bool_)
    logs = (q_log, E_log, Em_log, V_log, Va_log, s_log, d_log, dh_log, r_log)
    flags = (ev_log, lost_log)
    for r in range(xp0s.shape[0]):
        ev_log[:] = False
        lost_log[:] = False
        sample_stages(dt, tc, d_offs[r], d_amps[r], d_freqs[r], d_phases[r], dist)
        xp[:] = xp0s[r]
        x[:] = x0s[r]
        z[:] = z0s[r]
        w[:] = w0s[r]
        ws[:] = ws0s[r]
        wa[:] = wa0s[r]
        pend_flag[:] = False
        params = (pss[r], pcs[r], pos[r], pts[r], pas[r])
        code, last = run_loop(n, dt, ref, dist, noises[r], losts[r], ta, tb, kernel_codes, xp,
                              pps[r], params, ws, x, z, z_next, w, wa, max_error, delay, pend,
                              pend_flag, k_scratch, logs, flags, False)
        out[r, COL_STATUS] = code
        run_metrics_k(dt, last, E_log, V_log, Va_log, d_log, dh_log, r_log, ev_log, lost_log,
                      mp, out[r, COL_METRICS:])
    return out


# --------------------------------------------------------------------------- one chunk

@lru_cache(maxsize=8)
def _base(scenario_json: str):
    """Once per process and scenario: the validated scenario, its plain data without
    ``[montecarlo]``, the nominal run (the scenario without ``[montecarlo]``) and its packed loop,
    the run template (:func:`_template`), the reference's start and the variations' nominal
    values (:func:`_draw`'s ``start`` and ``nominals``)."""
    from etsmc.simulate import build_loop

    sc = Scenario.model_validate_json(scenario_json)
    data = sc.model_dump(mode="json")
    base = _listify({k: v for k, v in data.items() if k != "montecarlo"})
    start = _start(sc) if any(v.dist == "disc_pose" for v in sc.montecarlo.vary) else None
    nominal = sc.with_sections(montecarlo="{}")
    return sc, base, nominal, build_loop(nominal), _template(sc, base), (start, _nominals(sc, base))


_SLOT = "\x00etsmc-slot-{}\x00"


def _template(sc: Scenario, base: dict) -> dict[str, tuple[list[str], list[int]]] | None:
    """For each section the variations touch, its JSON text as pieces between the sampled
    values and the values' indices, in text order; ``None`` if a value's place cannot be found
    once in its section's text (then each run's data is built and validated in full; a key
    varies once, :class:`etsmc.config.MonteCarloSpec`).

    A run's scenario is the nominal one (without its ``[montecarlo]`` section: the variations
    were checked on the whole study before any run, :func:`check_variations`) with the sampled
    values in place: the varied sections' texts are the pieces joined around the values'
    ``repr`` (the text ``json.dumps`` would give), validated by
    :meth:`etsmc.config.Scenario.with_sections`; the other sections are the nominal's.
    """
    keys = [v.key for v in sc.montecarlo.vary]
    markers, i = [], 0
    for v in sc.montecarlo.vary:
        n = 3 if v.dist == "disc_pose" else 1
        markers += [_SLOT.format(i + j) for j in range(n)]
        i += n
    data = _apply(sc, base, markers)
    tokens = [json.dumps(m) for m in markers]
    out, seen = {}, 0
    for section in dict.fromkeys(key.split(".")[0] for key in keys):
        text = json.dumps(data[section], allow_nan=True)
        if any(text.count(t) > 1 for t in tokens):
            return None
        order = sorted((j for j, t in enumerate(tokens) if t in text),
                       key=lambda j: text.index(tokens[j]))
        pieces = []
        for j in order:
            head, text = text.split(tokens[j])
            pieces.append(head)
        out[section] = ([*pieces, text], order)
        seen += len(order)
    return out if seen == len(markers) else None


def _run_scenario(sc: Scenario, base: dict, nominal: Scenario, template, values: list[float]
                  ) -> Scenario:
    """The validated scenario of one run from its sampled ``values``."""
    if template is None:
        return Scenario.model_validate(_apply(sc, base, values))
    texts = {}
    for section, (pieces, order) in template.items():
        parts = [pieces[0]]
        for i, piece in zip(order, pieces[1:], strict=True):
            parts += [repr(values[i]), piece]
        texts[section] = "".join(parts)
    return nominal.with_sections(**texts)


def run_batch(scenario_json: str, start: int, stop: int, seed: int
              ) -> tuple[list[list[float]], np.ndarray]:
    """The sampled inputs of runs ``start .. stop - 1`` and their outcomes, an array of columns
    :data:`OUTCOMES` (the metric row of run ``i`` is ``out[i, COL_METRICS:]``, offsets
    :data:`etsmc.metrics.M`)."""
    from etsmc.simulate import build_loop

    sc, base, nominal, loop0, template, drawing = _base(scenario_json)
    own_seeds = seeds_per_run(sc)
    runs, loops, inputs = [], [], []
    for run in range(start, stop):
        values = _draw(sc, base, run, seed, *drawing)
        runs.append(_run_scenario(sc, base, nominal, template, values))
        run_sd = run_seed(seed, run) if own_seeds else None
        loops.append(build_loop(runs[-1], reference=loop0.ref, like=(nominal, loop0),
                                seed=run_sd))
        inputs.append(values if run_sd is None else [*values, run_sd])
    stack = lambda name: _stack([getattr(lp, name) for lp in loops])
    dist = lambda name: _stack([getattr(lp.disturbance, name) for lp in loops])
    n = loop0.n_steps + 1
    out = np.full((len(loops), len(OUTCOMES)), np.nan)
    kinds = loop0.kernel_codes()
    tab = loop0.tableau
    if getattr(loop0.plant, "stepped", False):  # a plant stepped from Python: run by run
        _stepped_batch(runs, loops, out)
    else:
        drivers(*loop0.components()).batch_metrics(
            n, loop0.dt, loop0.ref, np.stack([lp.plant_state() for lp in loops]),
            dist("offset"), dist("amp"), dist("freq"), dist("phase"), tab.a, tab.b, tab.c, kinds,
            stack("plant_p"), stack("sensor_p"), stack("sensor_w0"), stack("noise"),
            stack("controller_p"), stack("controller_x0"), stack("observer_p"),
            stack("observer_z0"), stack("trigger_p"), stack("trigger_w0"), stack("actuator_p"),
            stack("actuator_w0"), float(loop0.max_error), int(loop0.delay), stack("lost"),
            sc.metrics.pack(), out)
    _judge(nominal, runs, loops, out)
    out[:, COL_SUCCESS] = ((out[:, COL_STATUS] == 0) & (out[:, COL_METRICS + M.position_error]
                                                        < sc.montecarlo.max_position_error))
    return inputs, out


def _stepped_batch(runs: list[Scenario], loops, out: np.ndarray) -> None:
    """The runs of a plant stepped from Python (MuJoCo's), one by one through
    :func:`etsmc.engine.run_stepped`, their metrics by the same reducer as the compiled batch's
    (slow: a run at a time; the numbers a single run gives)."""
    from etsmc.engine import CODE_OK, CODE_SINGULAR, run_stepped
    from etsmc.metrics import metric_row

    for i, (run_sc, lp) in enumerate(zip(runs, loops, strict=True)):
        res = run_stepped(lp, run_sc.plant.build(run_sc), velocity=run_sc.robot.initial_velocity)
        code = {"ok": CODE_OK, "singular": CODE_SINGULAR}.get(res.status)
        if code is None:  # diverged: non-finite or beyond max_error, as the message says
            code = 1 if "non-finite" in res.message else 2
        out[i, COL_STATUS] = code
        out[i, COL_METRICS:] = metric_row(res, run_sc.metrics)


def _stack(arrays: list[np.ndarray]) -> np.ndarray:
    """The runs' arrays as rows of one C-contiguous array; one array shared by every run (a
    section no variation touches, :func:`etsmc.simulate.build_loop`'s ``like``) is repeated."""
    first = arrays[0]
    if all(a is first for a in arrays):
        return np.repeat(first[None], len(arrays), axis=0)
    return np.ascontiguousarray(np.stack(arrays))


def _judge(sc: Scenario, runs: list[Scenario], loops, out: np.ndarray) -> None:
    """Mark the finished runs that :func:`etsmc.checks.judge` finds broken down as degraded
    (status 4), each judged on its own scenario ``runs[i]`` (a study may vary the surface or the
    observer, whose parameters set the thresholds), initial error and disturbance bound."""
    from etsmc import checks
    from etsmc.plant import posture_error

    rows = out[:, COL_METRICS:]
    omega_m = checks.bounds(sc).omega_m
    # an observer with an adaptive gain declares the level it tends to (kinds do not vary)
    adaptive = callable(getattr(sc.observer, "adaptive_level", None))
    d_bar = np.stack([lp.disturbance.bound() for lp in loops])
    # Runs that no rule of judge can flag, found at once (judge's own thresholds; a lower bound
    # of the adaptive level): only the others are judged one by one. The thresholds are the
    # nominal scenario's when no run changes its surface or observer, else each run's.
    shared = all(r.surface is sc.surface and r.observer is sc.observer for r in runs)
    surfaces = [sc.surface] if shared else [r.surface for r in runs]
    x_tol = np.array([max(checks.ex_residual_bound(s, omega_m), s.xi) for s in surfaces])
    y_tol = np.array([s.xi for s in surfaces])
    dh = rows[:, [M.dhat_max_1, M.dhat_max_2]]
    e0 = rows[:, M.initial_position_error]
    with np.errstate(invalid="ignore"):
        suspect = ((rows[:, M.max_x] > x_tol) | (rows[:, M.max_y] > y_tol)
                   | ((e0 >= checks.CONVERGE_FROM)
                      & (rows[:, M.position_error] >= checks.CONVERGE_FACTOR * e0))
                   | np.any(dh > checks.ESTIMATE_FACTOR * d_bar + checks.ESTIMATE_MARGIN, axis=1))
        if adaptive:  # r_bar >= adaptive_level of d_bar alone (Delta_bar_1 >= d_bar_1)
            floor = (checks.adaptive_level(sc.observer, d_bar) if shared else
                     np.stack([checks.adaptive_level(r.observer, d) for r, d in zip(runs, d_bar,
                                                                                   strict=True)]))
            suspect |= np.any(rows[:, [M.r_end_1, M.r_end_2]] > checks.R_RUNAWAY * floor, axis=1)
    for i, lp in enumerate(loops):
        if out[i, COL_STATUS] != 0 or not suspect[i]:
            continue
        run_sc = runs[i]
        E0 = posture_error(tuple(lp.q0), lp.ref[0])
        r_bar = (checks.adaptive_level(run_sc.observer, checks.region(
            run_sc.surface, omega_m, E0, d_bar[i])[3]) if adaptive else None)
        summary = checks.RunSummary.from_row(rows[i])
        if any(d.degrades for d in checks.judge(run_sc, omega_m, d_bar[i], r_bar, summary)):
            out[i, COL_STATUS] = STATUS_DEGRADED


def run_chunk(scenario_json: str, start: int, stop: int, seed: int) -> list[list]:
    """Rows ``[run, *inputs, *outcomes]`` of runs ``start .. stop - 1``."""
    inputs, out = run_batch(scenario_json, start, stop, seed)
    return [[run, *vals, *row] for run, vals, row in
            zip(range(start, stop), inputs, out.tolist(), strict=True)]


# --------------------------------------------------------------------------- the study

def chunks(runs: int, size: int) -> list[tuple[int, int]]:
    return [(a, min(a + size, runs)) for a in range(0, runs, size)]


def _chunk_path(out: Path, index: int) -> Path:
    return out / "chunks" / f"chunk_{index:05d}.csv"


INT_COLUMNS = {"run", "status", "success", SEED_COLUMN, *(m.key for m in METRICS if m.count)}
"""Columns of whole numbers, written without a decimal point (a seed copied from ``runs.csv``
into a scenario file must be a TOML integer)."""


def _write_rows(path: Path, header: list[str], rows: Iterable[list]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    whole = [name in INT_COLUMNS for name in header]
    for row in rows:
        w.writerow([int(v) if w_ and isinstance(v, float) and v.is_integer() else
                    repr(float(v)) if isinstance(v, float) else v
                    for v, w_ in zip(row, whole, strict=True)])
    write_text_atomic(path, buf.getvalue())


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    """Header and values of a runs table written by this module."""
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]]).reshape(-1, len(rows[0]))


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def _finished(out: Path, manifest: dict) -> bool:
    """Every chunk of the study described by ``manifest`` (its runs and chunk size) is saved."""
    try:
        parts = chunks(int(manifest["runs"]), int(manifest["chunk_size"]))
    except (KeyError, TypeError, ValueError):
        return False
    return all(_chunk_path(out, i).exists() for i in range(len(parts)))


MANIFEST_KEYS = (("scenario", "scenario"), ("runs", "number of runs"), ("seed", "seed"),
                 ("chunk_size", "chunk size"))
"""The settings of a study's ``manifest.json`` a ``--resume`` must repeat, with their names."""


def differs(old: dict, new: dict) -> str:
    """What of :data:`MANIFEST_KEYS` differs between a study's manifest ``old`` and ``new``:
    ``a different seed (1 there, 2 here)``, ``a different scenario and number of runs (6 there,
    8 here)`` (a scenario is too long to show on one line)."""
    parts = [name if key == "scenario" else f"{name} ({old.get(key)} there, {new.get(key)} here)"
             for key, name in MANIFEST_KEYS if old.get(key) != new.get(key)]
    if not parts:  # only the columns: an etsmc that names the varied inputs otherwise
        return "different varied inputs (columns of runs.csv)"
    return f"a different {' and '.join(parts)}"


def run_montecarlo(scenario: Scenario, runs: int, seed: int, out: Path, *, workers: int | None = None,
                   scheduler: str | None = None, resume: bool = False, chunk_size: int = 250,
                   progress: bool = True, log: Callable[[str], None] = print,
                   source: str | None = None,
                   note: Callable[[str], None] | None = None) -> dict:
    """Run (or finish, with ``resume``) a study; write the table, summary and figures.

    ``source`` names the scenario in error messages (its file; default its name). ``note`` gets
    the one line saying that ``resume`` found no study in ``out`` and starts one (scripts
    resume idempotently). Ctrl-C stops
    the study: the chunks written are kept and :class:`MonteCarloInterrupted` says how many runs
    they hold (``resume`` finishes it)."""
    if runs < 1:
        raise MonteCarloError(f"--runs must be >= 1, got {runs}")
    if seed < 0:
        raise MonteCarloError(f"--seed must be >= 0, got {seed}")
    check_variations(scenario, source or scenario.name)
    out = Path(out)
    header = ["run", *input_columns(scenario), *OUTCOMES]
    scenario_json = scenario.model_dump_json()
    manifest = {"scenario": json.loads(scenario_json), "runs": runs, "seed": seed,
                "chunk_size": chunk_size, "columns": header}
    mpath = out / "manifest.json"
    if mpath.exists():
        try:
            old = json.loads(mpath.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise MonteCarloError(f"{mpath}: unreadable study manifest ({exc}); choose another "
                                  "--out") from None
        if not isinstance(old, dict):
            raise MonteCarloError(f"{mpath}: unreadable study manifest (not a JSON object); "
                                  "choose another --out")
        started = any((out / "chunks").glob("chunk_*.csv")) if (out / "chunks").exists() else False
        if not resume and _finished(out, old):
            raise MonteCarloError(f"{out}: holds a finished Monte Carlo study "
                                  f"({old.get('runs')} runs, seed {old.get('seed')}); choose "
                                  "another --out")
        if not resume and (started or old != manifest):
            raise MonteCarloError(f"{out}: holds an unfinished Monte Carlo study; pass --resume "
                                  "to finish it, or choose another --out")
        if old != manifest:
            raise MonteCarloError(f"{out}: --resume with {differs(old, manifest)} than the "
                                  "study there")
    else:
        if resume:
            (note or _stderr)(f"{out}: nothing to resume, starting a new study")
        try:
            out.mkdir(parents=True, exist_ok=True)
            write_text_atomic(mpath, json.dumps(manifest, indent=2) + "\n")
        except OSError as exc:
            raise MonteCarloError(f"{out}: cannot write the study there "
                                  f"({exc.strerror or exc})") from None
    todo = [(i, a, b) for i, (a, b) in enumerate(chunks(runs, chunk_size))
            if not _chunk_path(out, i).exists()]
    done_runs = runs - sum(b - a for _, a, b in todo)
    if done_runs:
        log(f"resuming: {done_runs} runs already done, {runs - done_runs} to go")
    bar = _progress(runs, done_runs, progress)
    results = _execute(todo, scenario_json, seed, workers, scheduler)
    try:
        for i, rows in results:
            try:
                _write_rows(_chunk_path(out, i), header, rows)
            except OSError as exc:
                raise MonteCarloError(
                    f"{_chunk_path(out, i)}: cannot write ({exc.strerror or exc}); {done_runs} of "
                    f"{runs} runs are saved: make room and rerun with --resume") from None
            done_runs += len(rows)
            bar.update(len(rows))
    except KeyboardInterrupt:
        results.close()  # cancel what has not started, stop the workers, before saying so
        raise MonteCarloInterrupted(
            f"{out}: interrupted after {done_runs} of {runs} runs (kept in {out / 'chunks'}); "
            "rerun with --resume to finish") from None
    finally:
        results.close()
        bar.close()
    try:
        return finish(out, scenario, header, runs, chunk_size)
    except OSError as exc:
        raise MonteCarloError(f"{out}: cannot write the study's tables or figures "
                              f"({exc.strerror or exc}); every run is saved: make room and rerun "
                              "with --resume") from None


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", disable=not enabled, leave=False,
                dynamic_ncols=True)


def _execute(todo, scenario_json, seed, workers, scheduler):
    """Yield ``(chunk index, rows)`` as chunks complete.

    Closing the generator, or an exception in it (Ctrl-C included), cancels the chunks not yet
    started and stops the local worker processes; they ignore Ctrl-C themselves (the study
    handles it once) and, on Linux, are killed by the kernel if the study's process dies, so
    that no worker outlives it.
    """
    if not todo:
        return
    if scheduler:
        yield from _execute_dask(todo, scenario_json, seed, scheduler)
        return
    workers = min(workers or os.cpu_count() or 1, len(todo))
    if workers == 1:
        for i, a, b in todo:
            yield i, run_chunk(scenario_json, a, b, seed)
        return
    # Compile the batch kernel once here (a one-run chunk, discarded): numba's on-disk cache
    # then gives it to every worker without compiling again.
    run_chunk(scenario_json, todo[0][1], todo[0][1] + 1, seed)
    yield from in_processes([(i, run_chunk, (scenario_json, a, b, seed)) for i, a, b in todo],
                            workers, _worker_init, (os.getpid(),))


def in_processes(calls, workers: int, initializer, initargs: tuple):
    """Run ``calls`` (``(tag, function, args)`` each) in ``workers`` local processes (started
    by :data:`START_METHOD`, each running ``initializer(*initargs)`` first) and yield
    ``(tag, result)`` as each completes. On an error or an interruption (Ctrl-C) the calls not
    started are cancelled and the workers stopped; the results already yielded are the
    caller's to keep. A worker that dies (killed, out of memory, a crash in an extension) is a
    one-line :class:`MonteCarloError`."""
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(
        START_METHOD), initializer=initializer, initargs=initargs)
    finished = False
    try:
        futures = {pool.submit(fn, *args): tag for tag, fn, args in calls}
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except BrokenProcessPool as exc:
                raise MonteCarloError(f"a worker process died ({exc}); the results written are "
                                      "kept: rerun with --resume") from None
            yield futures[fut], result
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:
            pool.shutdown(wait=False, cancel_futures=True)
            _stop(set(multiprocessing.active_children()) - before)


def _execute_dask(todo, scenario_json, seed, scheduler):
    yield from on_dask([(i, run_chunk, (scenario_json, a, b, seed)) for i, a, b in todo],
                       scheduler)


def on_dask(calls, scheduler: str):
    """Run ``calls`` (``(tag, function, args)`` each) on the Dask cluster whose scheduler is at
    ``scheduler`` and yield ``(tag, result)`` as each completes (the Monte Carlo chunks, the
    benchmark's (entry, task) pairs); closing the generator, or an error, cancels the calls not
    finished. A one-line :class:`MonteCarloError` without the Dask extra or when the scheduler
    cannot be reached."""
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise MonteCarloError("--scheduler needs the Dask extra: pip install 'etsmc[dask]'") \
            from None
    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise MonteCarloError(f"cannot reach the Dask scheduler at {scheduler!r}: "
                              f"{str(exc).splitlines()[0]}") from None
    with client:
        futures = {client.submit(fn, *args, pure=False): tag for tag, fn, args in calls}
        try:
            for fut in dask_completed(futures):
                yield futures[fut], fut.result()
        finally:
            client.cancel(list(futures))  # nothing for the finished ones


START_METHOD = "spawn"
"""How local workers start: ``spawn`` works on every platform (``fork`` fails on Windows and is
fragile on macOS) and keeps each worker a direct child of the study, which the Ctrl-C handling
and the death signal rely on; the numbers do not depend on it (each run draws from
``default_rng([seed, run])``)."""


def _worker_init(parent: int) -> None:
    """Worker start: ignore Ctrl-C (the parent stops the study) and die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


def _stop(processes: set, grace: float = 2.0) -> None:
    """Terminate ``processes`` and reap them (killed if they outlast ``grace`` seconds)."""
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(grace)
        if proc.is_alive():
            proc.kill()
            proc.join()


def finish(out: Path, scenario: Scenario, header: list[str], runs: int, chunk_size: int) -> dict:
    """Concatenate the chunks into ``runs.csv``; write ``summary.json`` / ``.md`` and figures."""
    table = np.concatenate([read_table(_chunk_path(out, i))[1]
                            for i in range(len(chunks(runs, chunk_size)))])
    table = table[np.argsort(table[:, 0])]
    rows = [[int(r[0]), *r[1:].tolist()] for r in table]
    _write_rows(out / "runs.csv", header, rows)
    summary = summarize(scenario, header, table)
    write_json_atomic(out / "summary.json", summary)
    write_text_atomic(out / "summary.md", summary_markdown(summary))
    _figures(out, header, table, scenario)
    return summary


def summarize(scenario: Scenario, header: list[str], table: np.ndarray) -> dict:
    col = {name: table[:, header.index(name)] for name in header}
    finished = np.isin(col["status"], FINISHED)
    inputs = header[1:header.index("status")]
    quant = {}
    for key in SUMMARY_KEYS:  # over every finished run: ok and degraded alike
        vals = col[key][finished & np.isfinite(col[key])]
        quant[key] = ({f"q{int(q * 100):02d}": float(np.quantile(vals, q)) for q in QUANTILES}
                      | {"mean": float(vals.mean()), "finite": len(vals)}
                      if len(vals) else {"finite": 0})
    # the worst first: runs that did not finish, then the largest steady-state position error
    order = np.argsort(np.where(finished & np.isfinite(col["position_error"]),
                                col["position_error"], np.inf), kind="stable")
    worst = [{"run": int(col["run"][i]), "status": STATUS_NAMES[int(col["status"][i])],
              "position_error": float(col["position_error"][i]),
              **{name: float(col[name][i]) for name in inputs}} for i in order[::-1][:5]]
    return {"runs": len(table), "finished": int(np.sum(finished)), "criterion": (
                f"status ok and max sqrt(E_x^2 + E_y^2) over t >= "
                f"{scenario.metrics.steady_start:g} s below "
                f"{scenario.montecarlo.max_position_error:g} m"),
            "success_rate": float(np.mean(col["success"] == 1)),
            "status_counts": {STATUS_NAMES[c]: int(np.sum(col["status"] == c))
                              for c in STATUS_NAMES},
            "quantiles": quant, "worst": worst}


def summary_markdown(s: dict) -> str:
    from etsmc.experiments.tables import fmt

    lines = [f"# Monte Carlo summary: {s['runs']} runs\n",
             f"Success: {s['criterion']}. **Success rate {100 * s['success_rate']:.2f} %**.\n",
             "Status: " + ", ".join(f"{k} {v}" for k, v in s["status_counts"].items()) + ".\n",
             f"Quantiles over the {s['finished']} finished runs (ok and degraded; a diverged or "
             "singular run has no numbers), each over the runs where the quantity is defined "
             "(`runs`; a settling time is undefined for a run that never settles):\n",
             "| quantity | runs | " + " | ".join(f"q{int(q * 100):02d}" for q in QUANTILES)
             + " | mean |",
             "|---" * (len(QUANTILES) + 3) + "|"]
    for key, q in s["quantiles"].items():
        if q.get("finite"):
            lines.append(f"| {key} | {q['finite']} | " + " | ".join(
                fmt(q[f'q{int(p * 100):02d}']) for p in QUANTILES) + f" | {fmt(q['mean'])} |")
        else:
            lines.append(f"| {key} | 0 | " + " | ".join("-" for _ in QUANTILES) + " | - |")
    lines.append("\nWorst runs by position error:\n")
    keys = list(s["worst"][0]) if s["worst"] else []
    lines.append("| " + " | ".join(keys) + " |")
    lines.append("|---" * len(keys) + "|")
    for w in s["worst"]:
        lines.append("| " + " | ".join(v if isinstance(v, str) else str(v) if k in INT_COLUMNS
                                       else fmt(v) for k, v in w.items()) + " |")  # seeds exact
    return "\n".join(lines) + "\n"


def axis_name(key: str) -> str:
    """A readable axis name for an input column: ``disturbance.d1.sinusoids.0.amplitude`` ->
    ``d1 sinusoid 0 amplitude``, ``robot.initial_pose.theta`` -> ``initial pose theta``."""
    parts = [p for p in key.split(".") if p not in ("robot", "disturbance", "controller",
                                                    "observer", "trigger", "simulation")]
    words = " ".join(p.rstrip("s") if p == "sinusoids" else p for p in parts).replace("_", " ")
    return (words or key) + _unit(key)


def _unit(key: str) -> str:
    """The unit of an input column where the key tells it (pose, disturbance amplitudes)."""
    if ".initial_pose." in f"{key}.":
        return " (rad)" if key.endswith(".theta") else " (m)" if key[-2:] in (".x", ".y") else ""
    if key.startswith("disturbance.") and key.rsplit(".", 1)[-1] in ("amplitude", "constant"):
        return " (m/s)" if ".d1." in key else " (rad/s)" if ".d2." in key else ""
    return ""


def _figures(out: Path, header: list[str], table: np.ndarray, scenario: Scenario) -> None:
    import textwrap

    from etsmc import plots

    col = {name: table[:, header.index(name)] for name in header}
    ok = np.isin(col["status"], FINISHED)  # as the summary
    color = plots.SCHEMES["proposed"].color
    fig, axes = plots.plt.subplots(2, 2, figsize=(9, 6.5))
    keys = ("settling_time_x", "iae_x", "energy", "position_error")
    for ax, key in zip(axes.ravel(), keys, strict=True):
        vals = col[key][ok & np.isfinite(col[key])]
        if key == "position_error" and len(vals):
            vals = np.log10(np.maximum(vals, 1e-12))
        # one bin when the values are equal to rounding (50 bins of no width cannot be drawn)
        spread = len(vals) and np.ptp(vals) > 1e-9 * max(float(np.max(np.abs(vals))), 1e-300)
        ax.hist(vals, bins=50 if spread else 1, color=color)
        ax.set_xlabel(metric_axis(key) if key != "position_error"
                      else r"$\log_{10}$ steady-state position error (m)")
        ax.set_ylabel("runs (count)")
        ax.grid(alpha=0.3)
    fig.suptitle(plots.escape(f"{scenario.name}: {len(table)} runs, {int(ok.sum())} finished"))
    fig.tight_layout()
    plots.save(fig, out / "histograms.png")
    inputs = header[1:header.index("status")]
    n = len(inputs)
    ncols = min(3, n)
    nrows = -(-n // ncols)
    fig, axes = plots.plt.subplots(nrows, ncols, figsize=(4.0 * ncols, 3.4 * nrows),
                                   squeeze=False, sharey=True)
    y = np.where(np.isfinite(col["position_error"]), col["position_error"], np.nan)
    good = col["success"] == 1
    top = np.nanmax(y) if np.any(np.isfinite(y)) else 1.0
    for ax, name in zip(axes.ravel(), inputs, strict=False):
        ax.semilogy(col[name][good], y[good], ".", ms=2, color=color, label="success")
        ax.semilogy(col[name][~good], np.where(np.isnan(y[~good]), top, y[~good]),
                    "x", ms=3, color="#D55E00", label="failure (diverged drawn at the top)")
        ax.axhline(scenario.montecarlo.max_position_error, color="0.5", ls="--", lw=0.8,
                   label="success threshold")
        ax.set_xlabel("\n".join(textwrap.wrap(plots.escape(axis_name(name)), 30)))
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    for row in axes:
        row[0].set_ylabel("steady-state position error (m)")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(plots.escape(f"{scenario.name}: position error against each varied input"))
    fig.tight_layout()
    plots.save(fig, out / "scatter.png")


__all__ = ["OUTCOMES", "MonteCarloError", "MonteCarloInterrupted", "read_table", "run_batch",
           "run_chunk", "run_montecarlo"]
