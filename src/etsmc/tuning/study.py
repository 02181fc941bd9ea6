"""A tuning study on optuna: trials of gains scored on a robustness set, in a storage that
survives a kill and can be shared by several processes and machines.

Sampler: NSGA-II (:class:`optuna.samplers.NSGAIISampler`, the default) searches a
multi-objective front directly, ranks infeasible trials by their total constraint violation
(constrained domination, so the theory checks and limits steer the search rather than just
filter it), costs nothing per trial, and works generation by generation: the study asks a whole
generation (``population`` trials), scores it on the workers, then tells it. The trials of a
study then depend only on its seed, not on the number of workers or on their timing. ``tpe``
(multivariate TPE, better with a few dozen trials) and ``random`` are the other choices, asked in
batches the same way.

Every trial is scored on the same robustness set: runs ``0 .. runs - 1`` of the scenario's
``[montecarlo]`` variations with the study's seed (run ``i`` draws from
``default_rng([seed, i])``: common random numbers across trials), through
:func:`etsmc.montecarlo.run_batch` (the compiled batch; each trial compiles nothing).
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import signal
import socket
import threading
from collections.abc import Callable

import numpy as np

from etsmc.config import Scenario, format_validation_error
from etsmc.tuning.objectives import check_margins, metric_margins, objective_values, summary
from etsmc.tuning.scenario import (
    TuneScenario,
    base_data,
    default_values,
    nominal_values,
    trial_scenario,
)
from etsmc.tuning.spec import TuneError, TuneSpec

STUDY_NAME = "etsmc-tune"
MANIFEST = "tune.json"


# --------------------------------------------------------------------------- one trial

def score(scenario_json: str, runs: int, seed: int) -> np.ndarray:
    """The outcomes of a trial's robustness set (compiled batch, no file written)."""
    from etsmc.montecarlo import run_batch

    return run_batch(scenario_json, 0, runs, seed)[1]


def evaluate(spec: TuneSpec, sc: Scenario, out: np.ndarray) -> dict:
    """Objective values, constraint margins and metric summary of a scored trial."""
    from etsmc.checks import check

    horizon = sc.simulation.duration
    margins = {**check_margins(spec, check(sc)), **metric_margins(spec, out, horizon)}
    return {"values": objective_values(spec, out, horizon), "margins": margins,
            "summary": summary(out, horizon)}


# --------------------------------------------------------------------------- storage, sampler

def open_storage(url: str):
    """An optuna RDB storage; a URL that cannot be opened raises :class:`TuneError`."""
    import optuna

    kwargs = {}
    if url.startswith("sqlite:///"):
        kwargs = {"creator": _sqlite_connect(url.removeprefix("sqlite:///"))}
    try:
        return optuna.storages.RDBStorage(url, engine_kwargs=kwargs)
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise TuneError(f"--storage {url!r}: cannot open the study storage: {first}") from None


def _sqlite_connect(path: str):
    """SQLite connections in write-ahead-log mode with ``synchronous = NORMAL``: a commit does
    not wait for the disk (each trial commits about ten times), yet a killed process loses no
    committed trial (only a power cut could lose the last ones); several processes share the
    file, waiting up to a minute for its lock."""
    import sqlite3

    def connect():
        con = sqlite3.connect(path, timeout=60.0, check_same_thread=False)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        return con

    return connect


def make_sampler(spec: TuneSpec):
    import optuna

    if spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=spec.population, seed=spec.seed)
    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=spec.seed, multivariate=True,
                                          n_startup_trials=spec.population)
    return optuna.samplers.RandomSampler(seed=spec.seed)


RNG_ATTR = "sampler_random_states"
"""Study attribute holding the sampler's random states after the last generation was drawn."""


def _random_states(sampler) -> list:
    """The numpy random states ``sampler`` draws from: its own and its random fallback's
    (private attributes of optuna's samplers, read defensively: none found, none saved)."""
    out = []
    for obj in (sampler, getattr(sampler, "_random_sampler", None)):
        rng = getattr(getattr(obj, "_rng", None), "rng", None)
        if rng is not None and hasattr(rng, "get_state"):
            out.append(rng)
    return out


def save_random_states(study, states: list) -> None:
    """Store the sampler's random ``states`` (``RandomState.get_state()`` of each of
    :func:`_random_states`) in the study, so that a resumed study draws what the uninterrupted
    one would have drawn next (a fresh sampler would start its stream again)."""
    study.set_user_attr(RNG_ATTR, [[name, keys.tolist(), pos, gauss, cached]
                                   for name, keys, pos, gauss, cached in states])


def restore_random_states(study, done: int, population: int) -> None:
    """Put back the states :func:`save_random_states` stored (nothing stored: nothing done).

    When the study stopped between generations (``done`` complete trials, a multiple of
    ``population``) and the stopped run had already chosen the parents of the next generation,
    that choice is forgotten so that it is made again: NSGA-II breaks its ties at random, and an
    uninterrupted study draws them there, before the children (optuna caches the choice in the
    study; a private key, cleared defensively)."""
    saved = study.user_attrs.get(RNG_ATTR)
    rngs = _random_states(study.sampler)
    if not saved or len(saved) != len(rngs):
        return
    for rng, (name, keys, pos, gauss, cached) in zip(rngs, saved, strict=True):
        rng.set_state((name, np.array(keys, dtype=np.uint32), pos, gauss, cached))
    prefix = getattr(study.sampler, "_get_parent_cache_key_prefix", None)
    if prefix is None or done == 0 or done % population:
        return
    key = prefix() + str(done // population)
    with contextlib.suppress(AttributeError):
        if study._storage.get_study_system_attrs(study._study_id).get(key) is not None:
            study._storage.set_study_system_attr(study._study_id, key, None)


def open_study(ts: TuneScenario, storage_url: str):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    directions = [o.direction for o in ts.spec.objective]
    storage = open_storage(storage_url)
    try:
        return optuna.create_study(storage=storage, sampler=make_sampler(ts.spec),
                                   study_name=f"{STUDY_NAME}-{ts.scenario.name}",
                                   directions=directions, load_if_exists=True)
    except ValueError as exc:
        raise TuneError(f"--storage {storage_url!r}: {exc}") from None


# --------------------------------------------------------------------------- executors

class _Inline:
    def submit(self, fn, *args):
        from concurrent.futures import Future

        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except Exception as exc:
            fut.set_exception(exc)
        return fut

    def close(self, cancel: bool = False) -> None:
        pass


class _Pool:
    """Local worker processes (spawned, ignoring Ctrl-C, dying with the study's process)."""

    def __init__(self, workers: int):
        from concurrent.futures import ProcessPoolExecutor

        from etsmc.montecarlo import START_METHOD, _worker_init

        self.before = set(multiprocessing.active_children())
        self.pool = ProcessPoolExecutor(max_workers=workers,
                                        mp_context=multiprocessing.get_context(START_METHOD),
                                        initializer=_worker_init, initargs=(os.getpid(),))

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def close(self, cancel: bool = False) -> None:
        from etsmc.montecarlo import _stop

        if cancel:
            self.pool.shutdown(wait=False, cancel_futures=True)
            _stop(set(multiprocessing.active_children()) - self.before)
        else:
            self.pool.shutdown(wait=True)


class _Dask:
    def __init__(self, address: str):
        try:
            from dask.distributed import Client
        except ImportError:
            raise TuneError("--scheduler needs the Dask extra: pip install 'etsmc[dask]'") \
                from None
        try:
            self.client = Client(address, timeout=10)
        except (OSError, TimeoutError, ValueError) as exc:
            raise TuneError(f"cannot reach the Dask scheduler at {address!r}: "
                            f"{str(exc).splitlines()[0]}") from None

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)

    def close(self, cancel: bool = False) -> None:
        self.client.close()


def executor(workers: int, scheduler: str | None):
    if scheduler:
        return _Dask(scheduler)
    return _Inline() if workers <= 1 else _Pool(workers)


# --------------------------------------------------------------------------- the study

def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover(study, log: Callable[[str], None]) -> int:
    """Fail the trials left running by a process of this machine that no longer exists; return
    how many. Their generation is drawn again from the sampler's saved random states
    (:func:`optimize`), so the study goes on as if it had not stopped."""
    from optuna.trial import TrialState

    host, n = socket.gethostname(), 0
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        owner = t.user_attrs.get("owner", ["", -1])
        if owner[0] == host and not _alive(int(owner[1])):
            study.tell(t.number, state=TrialState.FAIL)
            n += 1
    if n:
        log(f"resuming: {n} trial(s) interrupted by the stop are drawn and run again")
    return n


def suggest(trial, spec: TuneSpec) -> dict[str, float]:
    return {p.key: trial.suggest_float(p.key, p.low, p.high, log=p.log) for p in spec.param}


def optimize(ts: TuneScenario, study, trials: int, *, workers: int = 1,
             scheduler: str | None = None, log: Callable[[str], None] = print,
             progress: bool = True) -> int:
    """Run trials until the study holds ``trials`` finished (complete) ones; return how many
    this call finished. Generations of ``spec.population`` trials are asked, scored on the
    workers and told together."""
    from optuna.trial import TrialState
    from pydantic import ValidationError
    from tqdm import tqdm

    spec, sc = ts.spec, ts.scenario
    data = base_data(sc)
    host, pid = socket.gethostname(), os.getpid()
    done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    if done:
        log(f"resuming: {done} trial(s) already finished, {max(trials - done, 0)} to go")
    restore_random_states(study, done, spec.population)
    bar = tqdm(total=trials, initial=min(done, trials), unit="trial", disable=not progress,
               leave=False, dynamic_ncols=True)
    pool = executor(workers, scheduler)
    finished, in_flight = 0, []
    try:
        while True:
            states = [t.state for t in study.get_trials(deepcopy=False)]
            done = states.count(TrialState.COMPLETE)
            todo = trials - done - states.count(TrialState.RUNNING)
            if todo <= 0:
                break
            k = min(spec.population - done % spec.population, todo)
            batch = []
            for _ in range(k):
                with _deferred_interrupts():  # no trial is created without being tracked
                    trial = study.ask()
                    trial.set_user_attr("owner", [host, pid])
                    batch.append(trial)
                    in_flight.append(trial.number)
            drawn = []
            for trial in batch:  # every draw of the batch first, then the states, then scoring
                values = suggest(trial, spec)
                try:
                    drawn.append((trial, trial_scenario(data, spec, values)))
                except ValidationError as exc:
                    trial.set_user_attr("error", format_validation_error(exc))
                    drawn.append((trial, None))
            after_draws = [rng.get_state() for rng in _random_states(study.sampler)]
            jobs = [(trial, tsc, None if tsc is None else pool.submit(
                score, tsc.model_dump_json(), spec.runs, spec.seed)) for trial, tsc in drawn]
            # the whole batch is scored before any of it is told: a stop fails all of it, and the
            # batch is drawn again on resume from the states saved after the previous one
            outcomes = [(trial, None if fut is None else evaluate(spec, tsc, fut.result()))
                        for trial, tsc, fut in jobs]  # evaluated as the scores arrive
            with _deferred_interrupts():  # the batch told and the states saved, or neither
                _tell(study, outcomes, in_flight, bar)
                save_random_states(study, after_draws)
                finished += sum(res is not None for _, res in outcomes)
    except BaseException:
        pool.close(cancel=True)
        for number in in_flight:  # interrupted trials: failed, drawn again on resume
            with contextlib.suppress(Exception):
                study.tell(number, state=TrialState.FAIL)
        raise
    finally:
        bar.close()
    pool.close()
    return finished


def _tell(study, outcomes, in_flight: list, bar) -> None:
    """Tell the study a scored batch, ``(trial, evaluation)`` pairs: each trial's objectives and
    constraint margins, or its failure (``None``: a scenario its parameters made invalid)."""
    from optuna.trial import TrialState

    for trial, res in outcomes:
        if res is None:
            study.tell(trial, state=TrialState.FAIL)
        else:
            trial.set_user_attr("margins", res["margins"])
            for key, margin in res["margins"].items():  # optuna's constraints, <= 0 holds
                trial.set_constraint(key, margin)
            trial.set_user_attr("summary", _finite(res["summary"]))
            study.tell(trial, [_clip(v) for v in res["values"]])
            bar.update(1)
        in_flight.remove(trial.number)


@contextlib.contextmanager
def _deferred_interrupts():
    """Hold Ctrl-C back until the block is done: a SIGINT during it is remembered, and raised as
    ``KeyboardInterrupt`` at its end (in the main thread; elsewhere nothing is held)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda *_: caught.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _clip(v: float) -> float:
    """Objective values optuna stores: non-finite ones as a large finite number."""
    return v if math.isfinite(v) else math.copysign(1e300, v)


def _finite(d: dict) -> dict:
    return {k: (v if math.isfinite(v) else None) for k, v in d.items()}


def reference_points(ts: TuneScenario) -> dict[str, dict]:
    """The scenario's own values ("article") and today's defaults ("defaults") of the tuned
    keys, scored on the same robustness set as the trials."""
    points = {"article": nominal_values(ts.scenario, ts.spec)}
    defaults = default_values(ts.scenario, ts.spec)
    if defaults is not None:
        points["defaults"] = defaults
    data = base_data(ts.scenario)
    out = {}
    for name, values in points.items():
        sc = trial_scenario(data, ts.spec, values)
        res = evaluate(ts.spec, sc, score(sc.model_dump_json(), ts.spec.runs, ts.spec.seed))
        out[name] = {"params": values, "values": res["values"], "margins": res["margins"],
                     "summary": _finite(res["summary"])}
    return out


__all__ = ["MANIFEST", "open_study", "optimize", "reference_points"]
