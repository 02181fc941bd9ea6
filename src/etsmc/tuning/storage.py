"""Where a study's trials live, and how processes share them without losing or repeating work.

The trials are in optuna's RDB storage: SQLite in ``DIR/study.db`` by default, or any database
optuna supports (``--storage postgresql://...``), shared by every process that runs the study.

**Identity.** A study is named ``etsmc-tune-<scenario name>-<fingerprint>``, the first 12 hex
digits of :func:`etsmc.tuning.scenario.fingerprint` (the validated scenario and its ``[tune]``
section). A storage that holds a tuning study of the same scenario name but of another
fingerprint (another scenario or ``[tune]`` section under that name, or a study of an earlier
etsmc) is refused in one line: no trial of one study is ever written into another.

**Slots.** The planner (:mod:`etsmc.tuning.planner`) draws the same parameter sets, in the same
order, in every process; each draw has a *slot*, ``(batch, index)``. A trial is one attempt at a
slot: its user attributes hold the slot, the owner (host, process id, a token, the time) and,
once scored, the margins and the metric summary.

**Claims.** A process claims a slot by creating its trial, slot, parameters and owner together,
in one transaction. Among the trials of a slot that have not failed, the lowest-numbered one is
the slot's: optuna numbers a study's trials under a lock on the study, so when two processes
claim one slot at once the second sees the first and withdraws (its trial is failed with the
user attribute ``lost``, nothing scored). A kill can therefore only leave a trial running, with
its owner named.

**Telling.** A scored trial gets its margins, summary and constraints, then its values and the
state COMPLETE in the last write: until that write it is running, and a kill before it costs that
one trial. A draw whose parameters equal those of a complete trial (NSGA-II copies parents) is
not scored again: its trial is created complete, with the same results, in one write.

**Leases.** Each process renews a lease, a study system attribute, every :data:`HEARTBEAT`
seconds. A running trial is stale when its owner ran on this machine and is gone, or when its
owner's lease is older than :data:`GRACE` seconds (a process killed on another machine; the
clocks of the machines must agree to within a few seconds). Every process of the study fails the
stale trials it finds, and their slots are claimed again.
"""

from __future__ import annotations

import contextlib
import math
import os
import random
import re
import socket
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime

from etsmc.tuning.planner import Draw, Result, distributions, params_key
from etsmc.tuning.spec import TuneError, TuneSpec

STUDY_PREFIX = "etsmc-tune"
SLOT, GENERATION, OWNER = "slot", "generation", "owner"
LOST, ERROR, COPY_OF = "lost", "error", "copy_of"
MARGINS, SUMMARY = "margins", "summary"
CONSTRAINT = "constraints:"
"""The system attribute prefix under which :meth:`optuna.trial.Trial.set_constraint` keeps a
constraint (optuna's own tools read the feasibility of the stored trials from it)."""
LEASE = "etsmc:lease:"
HEARTBEAT = 10.0
"""Seconds between a process's renewals of its lease."""
GRACE = 60.0
"""Seconds after which a lease that was not renewed marks its owner's trials stale."""
ATTEMPTS = 6
"""Tries of one storage operation that met a concurrent writer (SQLite's lock, a table being
created by another process) before it is reported."""


# --------------------------------------------------------------------------- opening

def open_storage(url: str):
    """An optuna RDB storage; a URL that cannot be opened raises :class:`TuneError`. Processes
    opening one new storage at once (a shared start) race to create its tables: the ones that
    lose try again."""
    import optuna
    from sqlalchemy.exc import DBAPIError

    optuna.logging.set_verbosity(optuna.logging.WARNING)  # no line per study or trial
    kwargs = {}
    if url.startswith("sqlite:///"):
        kwargs = {"creator": _sqlite_connect(url.removeprefix("sqlite:///"))}
    for attempt in range(ATTEMPTS):
        try:
            return optuna.storages.RDBStorage(url, engine_kwargs=kwargs)
        except (DBAPIError, optuna.exceptions.StorageInternalError) as exc:
            if attempt == ATTEMPTS - 1:
                raise TuneError(f"--storage {url!r}: cannot open the study storage: "
                                f"{_first(exc)}") from None
            time.sleep(random.uniform(0.1, 0.5) * (attempt + 1))
        except Exception as exc:  # no such driver, a malformed URL: no use trying again
            raise TuneError(f"--storage {url!r}: cannot open the study storage: "
                            f"{_first(exc)}") from None
    raise AssertionError("unreachable")


def _first(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _sqlite_connect(path: str):
    """SQLite connections in write-ahead-log mode with ``synchronous = NORMAL``: a commit does
    not wait for the disk, yet a killed process loses no committed write (only a power cut could
    lose the last ones); several processes share the file, waiting up to a minute for its
    lock."""
    import sqlite3

    def connect():
        con = sqlite3.connect(path, timeout=60.0, check_same_thread=False)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        return con

    return connect


def _retry(fn: Callable, *args):
    """``fn(*args)``, tried again when a concurrent writer held the storage."""
    import optuna

    for attempt in range(ATTEMPTS):
        try:
            return fn(*args)
        except optuna.exceptions.StorageInternalError:
            if attempt == ATTEMPTS - 1:
                raise
            time.sleep(random.uniform(0.05, 0.2) * (attempt + 1))
    raise AssertionError("unreachable")


def study_name(scenario_name: str, fp: str) -> str:
    """The name of a study in its storage."""
    return f"{STUDY_PREFIX}-{scenario_name}-{fp[:12]}"


def _same_scenario(name: str, scenario_name: str) -> bool:
    """``name`` is the name of a tuning study of ``scenario_name`` (of any fingerprint, or of an
    etsmc from before fingerprints, which named it without one)."""
    return re.fullmatch(rf"{STUDY_PREFIX}-{re.escape(scenario_name)}(-[0-9a-f]{{12}})?",
                        name) is not None


def open_study(scenario_name: str, source: str, fp: str, spec: TuneSpec, url: str,
               where: str) -> TuneStudy:
    """The study of fingerprint ``fp`` in the storage at ``url``, created if the storage holds
    none; a storage holding a tuning study of ``scenario_name`` of another fingerprint is
    refused (:class:`TuneError` naming ``where``, the storage as the user gave it)."""
    import optuna
    from optuna.study import StudyDirection

    storage = open_storage(url)
    name = study_name(scenario_name, fp)

    def rivals() -> list[tuple[int, str]]:
        found = [s.study_name for s in _retry(storage.get_all_studies)]
        return sorted((_retry(storage.get_study_id_from_name, n), n) for n in found
                      if n != name and _same_scenario(n, scenario_name))

    def refuse(rival: str) -> TuneError:
        what = ("a study of an earlier etsmc, from before studies had fingerprints"
                if rival == f"{STUDY_PREFIX}-{scenario_name}" else
                "the study of another scenario or [tune] section under that name")
        return TuneError(f"{where}: holds {rival!r}, {what}, not {source}'s ({name!r}): "
                         "choose another --out or --storage, or rename the scenario")

    try:
        study_id = _retry(storage.get_study_id_from_name, name)
    except KeyError:
        others = rivals()
        if others:
            raise refuse(others[0][1]) from None
        directions = [StudyDirection.MAXIMIZE if o.direction == "maximize"
                      else StudyDirection.MINIMIZE for o in spec.objective]
        try:
            study_id = _retry(storage.create_new_study, directions, name)
        except optuna.exceptions.DuplicatedStudyError:  # a shared start: another process was first
            study_id = _retry(storage.get_study_id_from_name, name)
        others = [o for o in rivals() if o[0] < study_id]
        if others:  # a rival created at the same instant, before this one: it is the storage's
            if not _retry(storage.get_all_trials, study_id, False):
                _retry(storage.delete_study, study_id)
            raise refuse(others[0][1]) from None
        for key, value in (("fingerprint", fp), ("scenario", source)):
            _retry(storage.set_study_user_attr, study_id, key, value)
    return TuneStudy(storage, study_id, name, spec)


def find_study(storage, name: str) -> int:
    """The id of the study ``name`` (for reading a study folder; :class:`TuneError` if the
    storage holds none of that name)."""
    try:
        return _retry(storage.get_study_id_from_name, name)
    except KeyError:
        raise TuneError(f"the study storage holds no study {name!r} any more") from None


# --------------------------------------------------------------------------- owners

@dataclass(frozen=True)
class Owner:
    """The process that claims trials."""

    host: str
    pid: int
    token: str
    """Unique to this run of the process (a process id is reused, a token never)."""

    @classmethod
    def here(cls) -> Owner:
        return cls(socket.gethostname(), os.getpid(), uuid.uuid4().hex[:16])

    def record(self) -> dict:
        return {"host": self.host, "pid": self.pid, "token": self.token, "at": time.time()}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def stale(trial, leases: dict[str, float], now: float, host: str) -> bool:
    """``trial`` (running) was left by a process that is gone: one of this machine that no longer
    exists, or one whose lease is older than :data:`GRACE` seconds (module docstring). A trial
    without an owner is not etsmc's to judge."""
    owner = trial.user_attrs.get(OWNER)
    if not isinstance(owner, dict) or SLOT not in trial.user_attrs:
        return False
    if owner.get("host") == host and not _alive(int(owner.get("pid", -1))):
        return True
    last = max(float(owner.get("at", 0.0)), float(leases.get(owner.get("token"), 0.0)))
    return now - last > GRACE


class Lease:
    """Renews ``owner``'s lease every :data:`HEARTBEAT` seconds from a thread (a failed renewal
    is tried again at the next one)."""

    def __init__(self, storage, study_id: int, owner: Owner):
        self._renew = lambda: storage.set_study_system_attr(study_id, LEASE + owner.token,
                                                            time.time())
        self._stop = threading.Event()
        _retry(self._renew)  # before the first claim
        self._thread = threading.Thread(target=self._run, name="etsmc-tune-lease", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(HEARTBEAT):
            with contextlib.suppress(Exception):  # the storage busy for a moment: next time
                self._renew()

    def close(self) -> None:
        self._stop.set()
        self._thread.join()


# --------------------------------------------------------------------------- the trials

def slot_of(trial) -> tuple[int, int] | None:
    slot = trial.user_attrs.get(SLOT)
    return (int(slot[0]), int(slot[1])) if isinstance(slot, list) and len(slot) == 2 else None


class View:
    """The study's trials as this process last read them, by number and by slot. A finished
    trial never changes; a refresh reads the trials created since and the running ones."""

    def __init__(self, storage, study_id: int):
        self._storage, self._sid = storage, study_id
        self.trials: dict[int, object] = {}
        self._slots: dict[tuple[int, int], list[int]] = {}
        self._by_params: dict[str, int] = {}
        self._next = 0
        from optuna.trial import TrialState

        self._state = TrialState
        for t in _retry(storage.get_all_trials, study_id, False):
            self.put(t)

    def put(self, t) -> None:
        self.trials[t.number] = t
        self._next = max(self._next, t.number + 1)
        slot = slot_of(t)
        if slot is not None and t.number not in self._slots.setdefault(slot, []):
            self._slots[slot].append(t.number)
            self._slots[slot].sort()
        if t.state == self._state.COMPLETE and MARGINS in t.user_attrs:
            self._by_params.setdefault(params_key(t.params), t.number)

    def read_new(self, below: int | None = None) -> None:
        """Read the trials created since the last read (those numbered below ``below``)."""
        while below is None or self._next < below:
            try:
                tid = _retry(self._storage.get_trial_id_from_study_id_trial_number, self._sid,
                             self._next)
            except KeyError:
                return
            self.put(_retry(self._storage.get_trial, tid))

    def refresh(self, mine: set[int]) -> None:
        """Read the new trials, and again the running ones but this process's (``mine``)."""
        self.read_new()
        for number in [n for n, t in self.trials.items()
                       if not t.state.is_finished() and n not in mine]:
            self.put(_retry(self._storage.get_trial, self.trials[number]._trial_id))

    def running(self) -> list:
        return [t for t in self.trials.values() if t.state == self._state.RUNNING]

    def of_slot(self, slot: tuple[int, int]) -> list:
        return [self.trials[n] for n in self._slots.get(slot, [])]

    def winner(self, slot: tuple[int, int]):
        """The slot's trial: its lowest-numbered trial that has not failed (``None``: none)."""
        return next((t for t in self.of_slot(slot) if t.state != self._state.FAIL), None)

    def complete(self, slot: tuple[int, int]):
        t = self.winner(slot)
        return t if t is not None and t.state == self._state.COMPLETE else None

    def free(self, slot: tuple[int, int]) -> bool:
        return self.winner(slot) is None

    def result(self, d: Draw) -> Result | None:
        """The complete trial of ``d``'s slot as the sampler sees it."""
        t = self.complete(d.slot)
        return None if t is None else (list(t.values), dict(t.user_attrs[MARGINS]))

    def source(self, params: dict[str, float]):
        """A complete trial of these parameters (its results are a draw's of the same)."""
        number = self._by_params.get(params_key(params))
        return None if number is None else self.trials[number]

    def reported(self) -> list:
        """The trials a study's tables show, by number: each slot's trial, its interrupted
        attempts and the first record of an invalid draw; not the claims that lost nor the
        extra records of a slot that two processes completed at once."""
        out = []
        for slot, numbers in self._slots.items():
            ts = [self.trials[n] for n in numbers]
            win = self.winner(slot)
            invalid = [t for t in ts if ERROR in t.user_attrs]
            for t in ts:
                if t is win or (t.state == self._state.FAIL and LOST not in t.user_attrs
                                and ERROR not in t.user_attrs and (win is None or t.number
                                                                    < win.number)):
                    out.append(t)
            if invalid and win is None:
                out.append(invalid[0])
        out += [t for t in self.trials.values() if slot_of(t) is None]
        return sorted(out, key=lambda t: t.number)


class TuneStudy:
    """A study in its storage: its trials' claims and results (module docstring)."""

    def __init__(self, storage, study_id: int, name: str, spec: TuneSpec):
        self.storage, self.study_id, self.name, self.spec = storage, study_id, name, spec
        self.directions = [o.direction for o in spec.objective]
        self._dists = distributions(spec)

    def view(self) -> View:
        return View(self.storage, self.study_id)

    def empty(self) -> bool:
        """The study holds no trial."""
        try:
            _retry(self.storage.get_trial_id_from_study_id_trial_number, self.study_id, 0)
        except KeyError:
            return True
        return False

    def lease(self, owner: Owner) -> Lease:
        return Lease(self.storage, self.study_id, owner)

    def _template(self, d: Draw, state, user_attrs: dict, values=None, system_attrs=None):
        from optuna.trial import FrozenTrial

        now = datetime.now()
        return FrozenTrial(number=-1, state=state, value=None, values=values,
                           datetime_start=now,
                           datetime_complete=None if values is None and not state.is_finished()
                           else now,
                           params=dict(d.params), distributions=dict(self._dists),
                           user_attrs={SLOT: list(d.slot), GENERATION: d.generation,
                                       **user_attrs},
                           system_attrs=system_attrs or {}, intermediate_values={},
                           trial_id=-1)

    def _create(self, template):
        tid = _retry(self.storage.create_new_trial, self.study_id, template)
        return _frozen(template, number=_retry(self.storage.get_trial_number_from_id, tid),
                       trial_id=tid)

    def claim(self, d: Draw, owner: Owner, view: View):
        """Claim ``d``'s slot (one write: the trial, its parameters and owner); return the
        trial, or ``None`` if another process claimed the slot first (this claim is failed as
        ``lost``)."""
        from optuna.trial import TrialState

        t = self._create(self._template(d, TrialState.RUNNING, {OWNER: owner.record()}))
        view.read_new(below=t.number)  # the trials created since the last read: rival claims?
        view.put(t)
        win = view.winner(d.slot)
        if win.number == t.number:
            return t
        _retry(self.storage.set_trial_user_attr, t._trial_id, LOST, win.number)
        self.fail(_frozen(t, user_attrs={**t.user_attrs, LOST: win.number}), view)
        return None

    def tell(self, t, res: dict, view: View, hook: Callable[[str], None] = lambda _: None):
        """Store a scored trial's evaluation (:func:`etsmc.tuning.evaluate.evaluate`); its
        values and the state COMPLETE are the last write."""
        from optuna.trial import TrialState

        tid, margins, summary = t._trial_id, res["margins"], finite(res["summary"])
        _retry(self.storage.set_trial_user_attr, tid, MARGINS, margins)
        _retry(self.storage.set_trial_user_attr, tid, SUMMARY, summary)
        for key, margin in margins.items():
            _retry(self.storage.set_trial_system_attr, tid, CONSTRAINT + key, float(margin))
        hook("telling")
        values = [clip(v) for v in res["values"]]
        _retry(self.storage.set_trial_state_values, tid, TrialState.COMPLETE, values)
        done = _frozen(t, state=TrialState.COMPLETE, values=values,
                       datetime_complete=datetime.now(),
                       user_attrs={**t.user_attrs, MARGINS: margins, SUMMARY: summary},
                       system_attrs={**t.system_attrs,
                                     **{CONSTRAINT + k: float(m) for k, m in margins.items()}})
        view.put(done)
        return done

    def fail(self, t, view: View) -> None:
        """Fail a running trial (stopped, stale or lost); already finished: nothing."""
        import optuna
        from optuna.trial import TrialState

        try:
            _retry(self.storage.set_trial_state_values, t._trial_id, TrialState.FAIL)
        except optuna.exceptions.UpdateFinishedTrialError:  # finished meanwhile: read it
            view.put(_retry(self.storage.get_trial, t._trial_id))
            return
        view.put(_frozen(t, state=TrialState.FAIL, datetime_complete=datetime.now()))

    def record_invalid(self, d: Draw, view: View) -> None:
        """Keep a draw whose parameters make the scenario invalid, failed, with the reason."""
        from optuna.trial import TrialState

        view.put(self._create(self._template(d, TrialState.FAIL, {ERROR: d.error})))

    def copy(self, d: Draw, source, owner: Owner, view: View):
        """``d``'s trial, complete with the results of ``source`` (a complete trial of the same
        parameters: scoring is a function of the parameters), in one write."""
        from optuna.trial import TrialState

        user = {OWNER: owner.record(), MARGINS: source.user_attrs[MARGINS],
                SUMMARY: source.user_attrs.get(SUMMARY, {}), COPY_OF: source.number}
        system = {k: v for k, v in source.system_attrs.items() if k.startswith(CONSTRAINT)}
        t = self._create(self._template(d, TrialState.COMPLETE, user, list(source.values),
                                        system))
        view.read_new(below=t.number)
        view.put(t)
        return t

    def recover(self, view: View, owner: Owner) -> int:
        """Fail the stale running trials of the study (module docstring); return how many."""
        others = [t for t in view.running()
                  if (t.user_attrs.get(OWNER) or {}).get("token") != owner.token]
        if not others:
            return 0
        attrs = _retry(self.storage.get_study_system_attrs, self.study_id)
        leases = {k.removeprefix(LEASE): v for k, v in attrs.items() if k.startswith(LEASE)}
        now, n = time.time(), 0
        for t in others:
            if stale(t, leases, now, owner.host):
                self.fail(t, view)
                n += 1
        return n


def _frozen(t, **changes):
    from optuna.trial import FrozenTrial

    fields = {"number": t.number, "state": t.state, "value": None, "values": t.values,
              "datetime_start": t.datetime_start, "datetime_complete": t.datetime_complete,
              "params": t.params, "distributions": t.distributions,
              "user_attrs": t.user_attrs, "system_attrs": t.system_attrs,
              "intermediate_values": {}, "trial_id": t._trial_id}
    return FrozenTrial(**{**fields, **changes})


def clip(v: float) -> float:
    """An objective value as the storage keeps it: a non-finite one as a large finite number
    (NSGA-II compares values; :func:`etsmc.tuning.results.trial_rows` undoes it)."""
    return v if math.isfinite(v) else math.copysign(1e300, v)


def finite(d: dict) -> dict:
    """A metric summary with its non-finite values as ``None`` (JSON)."""
    return {k: (v if math.isfinite(v) else None) for k, v in d.items()}


__all__ = ["GRACE", "HEARTBEAT", "Lease", "Owner", "TuneStudy", "View", "clip", "find_study",
           "finite", "open_storage", "open_study", "slot_of", "stale", "study_name"]
