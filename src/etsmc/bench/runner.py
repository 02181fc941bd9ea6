"""Run a tier of a suite for a set of entries; every (entry, task) result written atomically.

Each (entry, task) is one call of the Monte Carlo batch engine (:func:`etsmc.montecarlo.run_batch`)
on the entry's task scenario with the suite's seed: run ``i`` draws its pose from
``default_rng([seed, i])`` and its sensor noise and packet losses from
:func:`etsmc.randomness.run_seed` ``(seed, i)``, neither of which depends on the entry, so every
entry is scored on the same draws (common random numbers). The metrics are the rows of the metric
registry (:data:`etsmc.montecarlo.OUTCOMES`), nothing else.

``OUT/bench.json`` names the suite, its version, the tier and the entries;
``OUT/results/ENTRY/TASK.json`` holds one (entry, task)'s runs, written when it completes, so that
a killed benchmark resumed with ``resume=True`` runs only what is missing and gives the identical
leaderboard (the leaderboard is always computed from these files).
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from pathlib import Path

from etsmc.bench.suite import BenchError, Entry, Suite, Task
from etsmc.montecarlo import OUTCOMES, SEED_COLUMN, input_columns, run_batch
from etsmc.result import write_json_atomic

MANIFEST = "bench.json"


class BenchInterrupted(BenchError):
    """The benchmark was interrupted (Ctrl-C); the results written are kept."""


# --------------------------------------------------------------------------- entries

def _kind_registered(role: str, kind: str) -> bool:
    from etsmc import components

    return kind in components.kinds(role)


def _import_object(spec: str):
    """The object ``module:name`` (``name`` may be dotted), imported; a :class:`BenchError` in
    one line if it does not import or is not there."""
    module, _, name = spec.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in name.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # any failure of someone's module is reported, not raised
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise BenchError(f"--controller {spec}: does not import: {type(exc).__name__}: "
                         f"{first}") from None
    return obj


def import_entry(spec: str) -> type:
    """The controller class of ``spec``, imported and registered (idempotent: a worker calls it
    again). ``module:Class``, a class, must be a controller component that passes the contract
    checks; ``module:callable``, any other callable (a function, an instance with
    ``__call__``), is a Gymnasium policy, wrapped as a component (:mod:`etsmc.bench.policy`).
    Anything else, or a failure, is a :class:`BenchError` in one line."""
    from etsmc import components
    from etsmc.bench import policy

    obj = _import_object(spec)
    if isinstance(obj, type):
        if getattr(obj, "role", None) != "controller":
            raise BenchError(f"--controller {spec}: a class must be a controller component "
                             f"(role = {getattr(obj, 'role', None)!r}); a Gymnasium policy is "
                             "a function or an instance with __call__")
        cls = obj
    elif callable(obj):
        kind = policy.kind_of(spec, obj)
        have = components.kinds("controller").get(kind)
        if have is not None and getattr(have, "policy", None) == spec:
            return have
        if have is not None:
            raise BenchError(f"--controller {spec}: the policy's name {kind!r} is a controller "
                             f"kind already (registered by {components.origin('controller', kind)}"
                             "); rename the callable")
        cls = policy.component(spec, obj)
    else:
        raise BenchError(f"--controller {spec}: neither a controller class nor a callable "
                         f"policy ({type(obj).__name__})")
    try:
        if cls is obj:  # a policy's component is etsmc's own; the policy is checked in run()
            components.check_component(cls)
        if components.kinds("controller").get(cls.name) is not cls:
            components.register(cls)
    except components.ComponentError as exc:
        raise BenchError(f"--controller {spec}: {exc}") from None
    return cls


def select_entries(suite: Suite, names: list[str] | None,
                   warn: Callable[[str], None]) -> tuple[dict[str, Entry], list[str]]:
    """The entries to score and the ``module:`` specifications among them (to import again
    where the entries run).

    Without ``names``: every entry of the suite whose kinds are registered (the others are
    skipped with one warning line each). Each name is an entry of the suite, a registered
    controller kind (a plug-in's included), a ``module:Class`` or a ``module:callable`` (a
    Gymnasium policy, :func:`import_entry`); a controller entered by kind runs with the suite's
    ``[custom]`` observer and trigger. A name that is none of these is a :class:`BenchError`.
    """
    chosen: dict[str, Entry] = {}
    imported: list[str] = []
    if not names:
        for name, entry in suite.entries.items():
            missing = [f"{role} kind {sec.get('kind')!r}" for role, sec in entry.sections().items()
                       if sec.get("kind") and not _kind_registered(role, sec["kind"])]
            if missing:
                warn(f"{suite.tag}: entry {name!r} skipped: {', '.join(missing)} is not "
                     "registered")
                continue
            chosen[name] = entry
        return chosen, imported
    for spec in names:
        if spec in suite.entries:
            chosen[spec] = suite.entries[spec]
            continue
        what = spec
        if ":" in spec:
            cls = import_entry(spec)
            kind = cls.name
            imported.append(spec)
            if getattr(cls, "policy", None) is not None:
                what = f"Gymnasium policy {spec}"
        elif _kind_registered("controller", spec):
            kind = spec
        else:
            from etsmc import components

            raise BenchError(f"--controller {spec!r}: not an entry of {suite.tag} "
                             f"({', '.join(suite.entries)}), a registered controller kind "
                             f"({', '.join(components.kinds('controller'))}), a module:Class or a "
                             "module:callable")
        chosen[kind] = Entry(label=f"{kind} ({what})", controller={"kind": kind},
                             **{k: dict(v) for k, v in suite.custom.items()})
    return chosen, imported


def check_policies(suite: Suite, tier: str, entries: dict[str, Entry]) -> None:
    """Call every policy entry (:mod:`etsmc.bench.policy`) on the first observation of ``tier``
    (its first task, from its first pose, at ``t = 0``): a one-line :class:`BenchError` naming
    the policy if it raises or its action is not 2 finite numbers, before anything runs."""
    from etsmc import components
    from etsmc.bench import policy

    registered = components.kinds("controller")
    first = suite.tasks(tier)[0]
    for name, entry in entries.items():
        cls = registered.get(entry.controller.get("kind"))
        if getattr(cls, "policy", None) is None:
            continue
        data, sc = first.scenario(name, entry)
        policy.check(cls.policy, cls.target, policy.designed(sc, data["robot"]["initial_pose"]))


def check_plants(suite: Suite, tier: str, entries: dict[str, Entry]) -> None:
    """Build once each plant stepped from Python (MuJoCo's) that the tasks of ``tier`` use: a
    one-line :class:`BenchError` naming the tier and the problem (a missing extra, a model that
    does not load) before anything runs, instead of every task failing."""
    name, entry = next(iter(entries.items()))
    seen = set()
    for task in suite.tasks(tier):
        plant = json.dumps(suite.conditions[task.condition].get("plant"), sort_keys=True)
        if plant in seen:
            continue
        seen.add(plant)
        try:
            _, sc = task.scenario(name, entry)
        except BenchError:  # this task's own refusal: score() records it, the others run
            seen.discard(plant)
            continue
        if not getattr(sc.plant, "stepped", False):
            continue
        try:
            sc.plant.build(sc)
        except Exception as exc:  # the plant's own one-line error (PlantError: the extra)
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise BenchError(f"--suite {tier}: task {task.name}: {first}") from None


# --------------------------------------------------------------------------- results

def result_path(out: Path, entry: str, task: str) -> Path:
    return out / "results" / entry / f"{task}.json"


def columns(scenario) -> list[str]:
    """The columns of a result's runs: the run, its drawn pose (and seed), then the outcomes."""
    cols = input_columns(scenario)
    return ["run", *cols, *([] if SEED_COLUMN in cols else [SEED_COLUMN]), *OUTCOMES]


def score(task: Task, name: str, entry: Entry) -> dict:
    """The runs of ``entry`` on ``task``: a result record. A scenario the entry cannot make, or
    an engine failure on it, is recorded (``error``) and every pose counts as diverged there;
    the benchmark goes on."""
    suite = task.suite
    record = {"suite": suite.suite.name, "version": suite.suite.version, "tier": task.tier,
              "task": task.name, "entry": name, "tolerance": task.tolerance,
              "poses": suite.tiers[task.tier].poses, "seed": suite.suite.seed, "error": None,
              "columns": [], "rows": []}
    try:
        _, sc = task.scenario(name, entry)
        inputs, out = run_batch(sc.model_dump_json(), 0, record["poses"], suite.suite.seed)
    except Exception as exc:  # someone's controller failing on one task must not stop the rest
        first = str(exc).splitlines()[0] if str(exc) else ""
        record["error"] = f"{type(exc).__name__}: {first}"
        return record
    record["columns"] = columns(sc)
    own_seed = SEED_COLUMN in input_columns(sc)
    for run, (vals, row) in enumerate(zip(inputs, out.tolist(), strict=True)):
        seed = [] if own_seed else [sc.simulation.seed]
        record["rows"].append([run, *vals, *seed, *row])
    return record


def manifest(suite: Suite, tier: str, entries: dict[str, Entry], imported: list[str]) -> dict:
    return {"suite": suite.suite.name, "version": suite.suite.version, "tier": tier,
            "seed": suite.suite.seed, "poses": suite.tiers[tier].poses,
            "tasks": [t.name for t in suite.tasks(tier)],
            "entries": {k: e.model_dump() for k, e in entries.items()}, "imported": imported}


def prepare(out: Path, suite: Suite, tier: str, entries: dict[str, Entry], imported: list[str],
            resume: bool) -> None:
    """Write ``OUT/bench.json``, or check the one there: a folder of another suite or version is
    refused, with or without ``resume``; one of this suite is refused without ``resume`` once it
    holds results, and with ``resume`` when its tier or entries differ."""
    want = manifest(suite, tier, entries, imported)
    path = out / MANIFEST
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise BenchError(f"{path}: unreadable benchmark manifest ({exc}); choose another "
                             "--out") from None
        if (old.get("suite"), old.get("version")) != (want["suite"], want["version"]):
            raise BenchError(f"{out}: holds results of suite {old.get('suite')} "
                             f"{old.get('version')}, not {suite.tag}: results of two suite "
                             "versions are never mixed; choose another --out")
        started = any((out / "results").rglob("*.json")) if (out / "results").is_dir() else False
        if not resume and (started or old != want):
            raise BenchError(f"{out}: holds a benchmark already; pass --resume to finish it, or "
                             "choose another --out")
        if old != want:
            raise BenchError(f"{out}: --resume with another tier or other entries than the "
                             f"benchmark there (tier {old.get('tier')}, entries "
                             f"{', '.join(old.get('entries', {}))})")
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_json_atomic(path, want)
    except OSError as exc:
        raise BenchError(f"{out}: cannot write the benchmark there ({exc.strerror or exc})") \
            from None


def _worker_start(parent: int, imported: list[str]) -> None:
    """A worker process: the Monte Carlo workers' start (ignore Ctrl-C, die with the parent),
    then the ``module:Class`` and ``module:callable`` entries imported and registered as in the
    parent."""
    from etsmc.montecarlo import _worker_init

    _worker_init(parent)
    _ready(imported)


_READY: set[str] = set()
"""The ``module:`` entries imported and registered in this process."""


def _ready(imported: list[str]) -> None:
    """Import and register the ``module:`` entries not yet imported in this process (a local
    worker at its start; a Dask worker, which has no start hook, before its first pair)."""
    for spec in imported:
        if spec not in _READY:
            import_entry(spec)
            _READY.add(spec)


def _score_pair(name: str, entry: Entry, task: Task, imported: list[str] = ()
                ) -> tuple[str, str, dict]:
    _ready(list(imported))
    return name, task.name, score(task, name, entry)


def _scored(todo: list, workers: int, imported: list[str], scheduler: str | None = None):
    """Yield ``(entry, task name, record)`` as the pairs of ``todo`` complete: in this process
    (``workers == 1``), in ``workers`` local processes, or on the Dask cluster at
    ``scheduler``; a Ctrl-C or an error stops them (what is not started is cancelled)."""
    from etsmc import montecarlo

    if scheduler:
        calls = [(None, _score_pair, (*pair, imported)) for pair in todo]
        try:
            for _, record in montecarlo.on_dask(calls, scheduler):
                yield record
        except montecarlo.MonteCarloError as exc:
            raise BenchError(str(exc)) from None
        return
    if workers <= 1 or len(todo) <= 1:
        for name, entry, task in todo:
            yield _score_pair(name, entry, task)
        return
    import os

    calls = [(None, _score_pair, pair) for pair in todo]
    try:
        for _, record in montecarlo.in_processes(calls, min(workers, len(todo)), _worker_start,
                                                 (os.getpid(), imported)):
            yield record
    except montecarlo.MonteCarloError as exc:  # a worker died: one line, the results kept
        raise BenchError(str(exc)) from None


def run(suite: Suite, tier: str, entries: dict[str, Entry], out: Path, *,
        imported: list[str] | None = None, resume: bool = False, progress: bool = True,
        workers: int = 1, scheduler: str | None = None,
        log: Callable[[str], None] = print) -> list[dict]:
    """Score every entry on every task of ``tier`` into ``out`` (in ``workers`` local
    processes, or on the Dask cluster at ``scheduler``); return the result records (every
    (entry, task), read back from their files, in the order of the entries and tasks: the same
    whatever the workers, the cluster or the interruptions)."""
    if tier not in suite.tiers:
        raise BenchError(f"{suite.tag}: tier {tier!r} does not exist (tiers: "
                         f"{', '.join(suite.tiers)})")
    if not entries:
        raise BenchError(f"{suite.tag}: no entry to score (every entry's kinds are missing)")
    out = Path(out)
    check_plants(suite, tier, entries)
    check_policies(suite, tier, entries)
    prepare(out, suite, tier, entries, imported or [], resume)
    tasks = suite.tasks(tier)
    pairs = [(n, e, t) for n, e in entries.items() for t in tasks]
    todo = [p for p in pairs if not result_path(out, p[0], p[2].name).exists()]
    if len(todo) < len(pairs):
        log(f"resuming: {len(pairs) - len(todo)} of {len(pairs)} (entry, task) results done")
    from tqdm import tqdm

    bar = tqdm(total=len(pairs), initial=len(pairs) - len(todo), unit="task",
               disable=not progress, leave=False, dynamic_ncols=True)
    done = len(pairs) - len(todo)
    results = _scored(todo, workers, imported or [], scheduler)
    try:
        for name, task_name, record in results:
            bar.set_postfix_str(f"{name} {task_name}", refresh=False)
            try:
                write_json_atomic(result_path(out, name, task_name), record)
            except OSError as exc:
                raise BenchError(f"{result_path(out, name, task_name)}: cannot write "
                                 f"({exc.strerror or exc}); what is written is kept: make room "
                                 "and rerun with --resume") from None
            done += 1
            bar.update(1)
    except KeyboardInterrupt:
        raise BenchInterrupted(f"{out}: interrupted after {done} of {len(pairs)} (entry, task) "
                               f"results (kept in {out / 'results'}); rerun with --resume to "
                               "finish") from None
    finally:
        results.close()
        bar.close()
    return [json.loads(result_path(out, n, t.name).read_text()) for n, _, t in pairs]


__all__ = ["MANIFEST", "BenchInterrupted", "check_plants", "check_policies", "columns",
           "import_entry", "prepare", "result_path", "run", "score", "select_entries"]
