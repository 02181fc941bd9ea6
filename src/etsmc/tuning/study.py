"""Running a tuning study: the draws claimed one by one, scored on the workers, told as they
arrive, by one process or by several sharing the storage.

Sampler: NSGA-II (:class:`optuna.samplers.NSGAIISampler`, the default) searches a
multi-objective front directly, ranks infeasible trials by their total constraint violation
(constrained domination, so the theory checks and limits steer the search rather than just
filter it), costs nothing per trial, and works generation by generation. ``tpe`` (multivariate
TPE, better with a few dozen trials) and ``random`` are the other choices, asked in batches of
``population`` the same way.

The loop of every process (:func:`optimize`): the planner (:mod:`etsmc.tuning.planner`) tells
its sampler each batch once the batch is complete in the storage and draws the next; the process
claims the first draws that no process holds (:mod:`etsmc.tuning.storage`), at most one per
worker, scores them and tells them; it reads the storage again between trials, fails the trials
of processes that are gone, and waits when the other processes hold the rest of a batch. The
study's trials depend on its seed alone: not on the number of workers or processes, on their
timing, or on where the study stopped.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable

from etsmc.tuning.evaluate import score_trial
from etsmc.tuning.planner import Planner, params_key
from etsmc.tuning.scenario import TuneScenario
from etsmc.tuning.spec import TuneError
from etsmc.tuning.storage import LOST, OWNER, Owner, TuneStudy

MANIFEST = "tune.json"
POLL = (0.02, 0.5)
"""Seconds between readings of the storage while this process waits for others: the shortest
wait first (another process's trial may end the batch at any moment), doubled up to the
longest while nothing changes."""
KILL_AT = "ETSMC_TUNE_KILL_AT"
"""Test hook: ``point:n`` (several, comma-separated) makes the study's process kill itself with
SIGKILL the ``n``-th time it reaches ``point``: ``drawn`` (the planner drew a batch), ``claimed``
(a trial was created, before anything else is written or read), ``scored`` (a score arrived,
nothing of it written), ``telling`` (margins written, not the values) or ``told`` (a trial
complete). The kill tests use it to stop a study at exact places; nothing else sets it."""


# --------------------------------------------------------------------------- executors

class _Inline:
    capacity = 1

    def submit(self, fn, *args):
        from concurrent.futures import Future

        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except Exception as exc:
            fut.set_exception(exc)
        return fut

    def wait(self, futures: list, timeout: float) -> list:
        return [f for f in futures if f.done()]

    def close(self, cancel: bool = False) -> None:
        pass


class _Pool:
    """Local worker processes (spawned, ignoring Ctrl-C, dying with the study's process)."""

    def __init__(self, workers: int):
        from concurrent.futures import ProcessPoolExecutor

        from etsmc.montecarlo import START_METHOD, _worker_init

        self.capacity = workers
        self.before = set(multiprocessing.active_children())
        self.pool = ProcessPoolExecutor(max_workers=workers,
                                        mp_context=multiprocessing.get_context(START_METHOD),
                                        initializer=_worker_init, initargs=(os.getpid(),))

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def wait(self, futures: list, timeout: float) -> list:
        from concurrent.futures import FIRST_COMPLETED, wait

        return list(wait(futures, timeout=timeout, return_when=FIRST_COMPLETED).done)

    def close(self, cancel: bool = False) -> None:
        from etsmc.montecarlo import _stop

        if cancel:
            self.pool.shutdown(wait=False, cancel_futures=True)
            _stop(set(multiprocessing.active_children()) - self.before)
        else:
            self.pool.shutdown(wait=True)


class _Dask:
    def __init__(self, address: str, capacity: int):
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
        self.capacity = capacity

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)

    def wait(self, futures: list, timeout: float) -> list:
        end = time.monotonic() + timeout
        while True:
            done = [f for f in futures if f.done()]
            if done or time.monotonic() >= end:
                return done
            time.sleep(0.01)

    def close(self, cancel: bool = False) -> None:
        self.client.close()


def executor(workers: int, scheduler: str | None, population: int):
    """Where trials are scored: inline, on ``workers`` local processes, or on a Dask cluster
    (a whole batch at a time)."""
    if scheduler:
        return _Dask(scheduler, population)
    return _Inline() if workers <= 1 else _Pool(workers)


# --------------------------------------------------------------------------- the loop

class _KillPoints:
    """The :data:`KILL_AT` test hook."""

    def __init__(self, spec: str | None):
        self.at: dict[str, int] = {}
        for part in filter(None, (spec or "").split(",")):
            point, _, n = part.partition(":")
            self.at[point.strip()] = int(n or 1)
        self.seen: dict[str, int] = {}

    def __call__(self, point: str) -> None:
        if point not in self.at:
            return
        self.seen[point] = self.seen.get(point, 0) + 1
        if self.seen[point] == self.at[point]:
            os.kill(os.getpid(), signal.SIGKILL)


def _interrupted(view, wanted) -> int:
    """Draws among ``wanted`` whose earlier attempts were stopped and that are not complete."""
    n = 0
    for d in wanted:
        tries = view.of_slot(d.slot)
        if view.complete(d.slot) is None and any(
                t.state.name == "FAIL" and OWNER in t.user_attrs and LOST not in t.user_attrs
                for t in tries):
            n += 1
    return n


def optimize(ts: TuneScenario, study: TuneStudy, trials: int, *, workers: int = 1,
             scheduler: str | None = None, log: Callable[[str], None] = print,
             progress: bool = True):
    """Run the study until its first ``trials`` members are complete (whoever runs them);
    return the storage's trials as this process read them last (a :class:`View`)."""
    from tqdm import tqdm

    spec = ts.spec
    kill = _KillPoints(os.environ.get(KILL_AT))
    owner = Owner.here()
    view = study.view()
    planner = Planner(ts, study.directions)
    lease = study.lease(owner)
    pool = None
    flights: dict[int, tuple] = {}  # trial number -> (draw, trial, future)
    bar = None
    try:
        study.recover(view, owner)
        for _ in range(planner.advance(trials, view.result)):
            kill("drawn")
        wanted = planner.wanted(trials)
        done = sum(view.complete(d.slot) is not None for d in wanted if d.member is not None)
        again = _interrupted(view, wanted)
        if again:
            log(f"resuming: {again} trial(s) interrupted by a stop are run again")
        held = sum(t.state.name == "COMPLETE" for t in view.reported())  # the whole study's
        if done >= trials and held > trials:
            log(f"resuming: the study holds {held} finished trial(s), more than the {trials} "
                "asked (--trials): nothing to run")
        elif done:
            log(f"resuming: {done} trial(s) already finished, {trials - done} to go"
                + (f" ({held} finished in the study)" if held > done else ""))
        bar = tqdm(total=trials, initial=min(done, trials), unit="trial", disable=not progress,
                   leave=False, dynamic_ncols=True)
        pool = executor(workers, scheduler, spec.population)
        pause = POLL[0]
        while True:
            for _ in range(planner.advance(trials, view.result)):
                kill("drawn")
            wanted = planner.wanted(trials)
            members = [d for d in wanted if d.member is not None]
            done = sum(view.complete(d.slot) is not None for d in members)
            bar.update(min(done, trials) - bar.n)
            if len(members) == trials and done == trials:
                break
            pending: set[str] = set()  # parameter sets of the draws not complete so far
            for d in wanted:
                if d.member is None:
                    if not view.of_slot(d.slot):
                        study.record_invalid(d, view)
                    continue
                key = params_key(d.params)
                if key in pending:  # an earlier draw of the same set: its results will do
                    continue
                if view.complete(d.slot) is None:
                    pending.add(key)
                if len(flights) >= pool.capacity:
                    break
                if not view.free(d.slot):
                    continue
                source = view.source(d.params)
                if source is not None:  # the same parameters, scored already
                    study.copy(d, source, owner, view)
                    continue
                with _deferred_interrupts():  # no trial is created without being tracked
                    t = study.claim(d, owner, view)
                    if t is not None:
                        flights[t.number] = (d, t, None)
                if t is None:
                    continue
                kill("claimed")
                flights[t.number] = (d, t, pool.submit(score_trial, d.scenario_json, spec))
            if flights:
                pause = POLL[0]
                futures = {f: n for n, (_, _, f) in flights.items()}
                for fut in pool.wait(list(futures), POLL[1]):
                    number = futures[fut]
                    d, t, _ = flights[number]
                    res = fut.result()
                    kill("scored")
                    with _deferred_interrupts():  # told and forgotten, or neither
                        with contextlib.suppress(_finished_error()):  # failed as stale meanwhile
                            study.tell(t, res, view, kill)
                        del flights[number]
                    kill("told")
            else:  # the other processes hold the rest of the batch
                time.sleep(pause)
                pause = min(2.0 * pause, POLL[1])
            view.refresh(mine=set(flights))
            study.recover(view, owner)
    except BaseException:
        if pool is not None:
            pool.close(cancel=True)
        for _, t, _ in flights.values():  # stopped trials: failed, claimed again on resume
            with contextlib.suppress(Exception):
                study.fail(t, view)
        raise
    finally:
        if bar is not None:
            bar.close()
        lease.close()
    pool.close()
    return view


def _finished_error():
    import optuna

    return optuna.exceptions.UpdateFinishedTrialError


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


__all__ = ["KILL_AT", "MANIFEST", "POLL", "executor", "optimize"]
