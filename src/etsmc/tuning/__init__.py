"""Automatic multi-objective tuning of a scenario's gains (``etsmc tune``), on optuna.

A scenario's ``[tune]`` section (:class:`etsmc.tuning.spec.TuneSpec`) names the parameters and
their ranges, the objectives, the constraints (rows of the theory checks, limits on metrics, a
success rate) and the robustness set. :func:`run_tune` runs (or resumes, or joins) the study,
whose trials live in optuna's storage (``DIR/study.db`` by default), and writes the results
(:mod:`etsmc.tuning.results`); :func:`show` reprints the front of a study folder.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

from etsmc.tuning.spec import TuneError, TuneSpec, parse_tune

EXIT_INFEASIBLE = 4
"""Exit status of ``etsmc tune`` when no trial meets every constraint."""


def require_optuna() -> None:
    """Refuse a tuning request when optuna (the ``tune`` extra) is missing, in one line."""
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise TuneError("etsmc tune needs optuna, which is not installed: "
                        "pip install 'etsmc[tune]'") from None


def _manifest(out: Path) -> dict | None:
    from etsmc.tuning.study import MANIFEST

    path = out / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TuneError(f"{path}: unreadable tuning manifest ({exc}); choose another --out") \
            from None


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def _note(message: str) -> None:
    print(message, file=sys.stderr)


def run_tune(scenario: str, trials: int | None, out: Path, *, resume: bool = False,
             workers: int = 1, storage: str | None = None, scheduler: str | None = None,
             log: Callable[[str], None] = print, warn: Callable[[str], None] = _warn,
             progress: bool = True, note: Callable[[str], None] | None = None) -> dict:
    """Run a tuning study of ``scenario`` into ``out`` (or resume it, or join the processes
    running it in the same storage); return its outcome (``front``, ``feasible``, ``closest``,
    ``files``). ``note`` gets the one line saying that ``resume`` found no study to continue and
    starts one (default: standard error). Raises :class:`TuneError` on bad input, before any trial runs."""
    require_optuna()
    from etsmc.result import write_text_atomic
    from etsmc.tuning.invariant import check_invariants
    from etsmc.tuning.scenario import fingerprint, load_tune_scenario
    from etsmc.tuning.storage import open_study
    from etsmc.tuning.study import MANIFEST, optimize

    ts = load_tune_scenario(scenario)
    check_invariants(ts, warn)
    n = trials if trials is not None else ts.spec.trials
    if n < 1:
        raise TuneError(f"--trials must be >= 1, got {n}")
    if workers < 1:
        raise TuneError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    url = storage or f"sqlite:///{(out / 'study.db').resolve()}"
    fp = fingerprint(ts)
    old = _manifest(out)
    if old is not None:
        if not resume:
            raise TuneError(f"{out}: holds a tuning study already; pass --resume to continue it, "
                            "or choose another --out")
        if old.get("fingerprint") is None:
            raise TuneError(f"{out}: holds a study of an earlier etsmc (before studies had "
                            "fingerprints), which this one cannot continue; choose another --out")
        if old["fingerprint"] != fp:
            raise TuneError(f"{out}: holds the study of another scenario or [tune] section "
                            f"({old.get('scenario')}, fingerprint {old['fingerprint'][:12]}), not "
                            f"{ts.source}'s ({fp[:12]}); choose another --out")
        if old.get("storage") != url:
            raise TuneError(f"{out}: --resume with another storage than the study there "
                            f"({old.get('storage')})")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TuneError(f"{out}: cannot create the study folder ({exc.strerror or exc})") from None
    where = f"--storage {url!r}" if storage else str(out / "study.db")
    study = open_study(ts.scenario.name, ts.source, fp, ts.spec, url, where)
    if old is None and not resume and not study.empty():
        raise TuneError(f"{where}: holds trials of this study already; pass --resume to "
                        "continue or join it")
    if old is None and resume and study.empty():  # scripts resume idempotently: say it
        (note or _note)(f"{out if storage is None else where}: nothing to resume, starting a "
                        "new study")
    if old is None:
        manifest = {"scenario": ts.source, "text": ts.text, "storage": url, "study": study.name,
                    "fingerprint": fp}
        try:
            write_text_atomic(out / MANIFEST, json.dumps(manifest, indent=2) + "\n")
        except OSError as exc:
            raise TuneError(f"{out}: cannot write the study there ({exc.strerror or exc})") \
                from None
    reference = _reference(out, ts)
    view = optimize(ts, study, n, workers=workers, scheduler=scheduler, log=log,
                    progress=progress)
    return write_results(out, ts, view, reference)


def _reference(out: Path, ts) -> dict:
    """The article's and the default point, scored once per study folder."""
    from etsmc.result import write_text_atomic
    from etsmc.tuning.evaluate import reference_points

    path = out / "reference.json"
    if path.exists():
        try:
            return json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            pass
    ref = reference_points(ts)
    write_text_atomic(path, json.dumps(_jsonable(ref), indent=2) + "\n")
    return json.loads(path.read_text())


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return math.copysign(1e300, obj)
    return obj


def write_results(out: Path, ts, view, reference: dict) -> dict:
    """trials.csv, front.csv/.md, front.png and the exported scenarios, from the study's trials
    as last read (a :class:`etsmc.tuning.storage.View`)."""
    from etsmc.result import write_text_atomic
    from etsmc.tuning import results as R

    rows = R.trial_rows(view.reported(), ts.spec)
    front = R.pareto(rows, ts.spec)
    R.write_csv(out / "trials.csv", rows)
    R.write_csv(out / "front.csv", front)
    done = sum(r["state"] == "COMPLETE" for r in rows)
    feasible = sum(r["feasible"] for r in rows)
    head = (f"# Pareto front: {ts.scenario.name}\n\n{done} complete trials, {feasible} feasible, "
            f"{len(front)} on the front; each scored on {ts.spec.runs} run(s) (seed "
            f"{ts.spec.seed}). Objectives: "
            + ", ".join(f"{o.name} ({o.direction})" for o in ts.spec.objective) + ".\n\n")
    table = R.front_table(front, ts.spec, reference)
    write_text_atomic(out / "front.md", head + table)
    R.front_figure(out / "front.png", rows, front, ts.spec, reference,
                   f"{ts.scenario.name}: {done} trials, {len(front)} on the front")
    files = R.export_points(out, ts, front) if front else []
    return {"front": front, "rows": rows, "table": table, "feasible": feasible,
            "complete": done, "closest": R.closest(rows) if not front else [], "files": files,
            "reference": reference}


def show(out: Path) -> dict:
    """The front of the study in ``out`` (nothing is run or written)."""
    require_optuna()
    import tomllib

    from etsmc.config import parse_scenario
    from etsmc.tuning import results as R
    from etsmc.tuning.scenario import TuneScenario, strip_tune
    from etsmc.tuning.storage import STUDY_PREFIX, View, find_study, open_storage

    old = _manifest(Path(out))
    if old is None:
        raise TuneError(f"{out}: no tuning study here (no tune.json); run 'etsmc tune SCENARIO "
                        f"--out {out}' first")
    spec = parse_tune(tomllib.loads(old["text"])["tune"], old["scenario"])
    sc = parse_scenario(strip_tune(old["text"]), source=old["scenario"])
    ts = TuneScenario(sc, spec, old["text"], old["scenario"])
    storage = open_storage(old["storage"])
    view = View(storage, find_study(storage, old.get("study", f"{STUDY_PREFIX}-{sc.name}")))
    rows = R.trial_rows(view.reported(), ts.spec)
    front = R.pareto(rows, spec)
    ref_path = Path(out) / "reference.json"
    reference = json.loads(ref_path.read_text()) if ref_path.exists() else {}
    return {"front": front, "rows": rows, "table": R.front_table(front, spec, reference),
            "complete": sum(r["state"] == "COMPLETE" for r in rows),
            "feasible": sum(r["feasible"] for r in rows), "closest": R.closest(rows),
            "name": sc.name}


__all__ = ["EXIT_INFEASIBLE", "TuneError", "TuneSpec", "require_optuna", "run_tune", "show"]
