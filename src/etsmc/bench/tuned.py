"""Tuned variants: entries whose gains are a named point of a shipped tuning study.

``etsmc tune STUDY --out DIR`` writes the study's Pareto front (``DIR/front.csv``,
``docs/tuning.md``); :func:`variant` takes its **knee** (:func:`knee`) and makes an entry of it:
the ``[controller]``, ``[observer]``, ``[trigger]`` and ``[surface]`` sections of the study's
scenario with the trial's values (:func:`etsmc.tuning.scenario.trial_scenario`, as the study's
exported points are made), and where it came from (study, trial, point, the command). The
entries live in the suite version's folder (``etsmc/bench/v1/tuned.toml``), written by::

    python -m etsmc.bench.tuned --suite-version v1 DIR:ENTRY ...

for each study folder ``DIR`` and the name ``ENTRY`` of what the study tunes (the suite's entry
of the same sections where there is one; the variant is named ``ENTRY@STUDY``). A study gives
the same trials on any machine (``docs/tuning.md``), so the file is reproducible from the
commands it records.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from etsmc.bench.suite import TUNED_FILE, VERSIONS_ROOT, BenchError, load_suite
from etsmc.result import write_text_atomic
from etsmc.tuning.results import toml_text

SECTIONS = ("controller", "observer", "trigger", "surface")
"""The sections of a study's scenario that a tuned entry takes (its tuned keys are among them)."""


def knee(points: list[dict], objectives: list[tuple[str, str]]) -> dict:
    """The knee of a Pareto front: each objective scaled to ``[0, 1]`` over the front (0 the
    best value, 1 the worst; an objective equal on every point counts 0), the point nearest the
    ideal point (every objective at 0) in the Euclidean norm; ties go to the better first
    objective, then the lower trial number.

    ``points`` are the front's rows (objective values by name, ``number`` the trial);
    ``objectives`` their ``(name, "minimize" | "maximize")``."""
    if not points:
        raise BenchError("the front has no point")
    cost = np.array([[float(p[name]) * (1.0 if d == "minimize" else -1.0)
                      for name, d in objectives] for p in points])
    lo, hi = cost.min(axis=0), cost.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    dist = np.sqrt((((cost - lo) / span) ** 2).sum(axis=1))
    best = min(range(len(points)),
               key=lambda i: (round(float(dist[i]), 12), cost[i, 0], int(points[i]["number"])))
    return points[best]


def _study(folder: Path):
    """The tuning scenario and front rows of the study in ``folder``."""
    from etsmc.tuning.scenario import load_tune_scenario
    from etsmc.tuning.spec import TuneError

    try:
        manifest = json.loads((folder / "tune.json").read_text())
        with open(folder / "front.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, ValueError) as exc:
        raise BenchError(f"{folder}: not a finished tuning study ({exc})") from None
    source = str(manifest.get("scenario", ""))
    if not source.startswith("<shipped "):
        raise BenchError(f"{folder}: a study of {source}, not of a shipped tuning scenario")
    name = source[len("<shipped "):-1]
    shipped = resources.files("etsmc") / "scenarios" / f"{name}.toml"
    if not shipped.is_file() or shipped.read_text(encoding="utf-8") != manifest.get("text"):
        raise BenchError(f"{folder}: the study ran another {name}.toml than the one shipped "
                         "with this etsmc; run it again")
    try:  # by its file: a folder named like the study in the working directory is no study
        return load_tune_scenario(str(shipped)), name, rows
    except TuneError as exc:
        raise BenchError(str(exc)) from None


def variant(folder: Path, entry: str, suite_version: str) -> tuple[str, dict]:
    """The tuned entry ``ENTRY@STUDY`` of the study in ``folder`` (module docstring; ``ENTRY``
    names what is tuned, the suite's entry of the same sections where there is one): its name
    and its data (the sections, a label, its ``source``)."""
    from etsmc.tuning.scenario import base_data, trial_scenario

    ts, study, rows = _study(Path(folder))
    suite = load_suite(suite_version)
    if not entry.isidentifier():
        raise BenchError(f"{entry!r}: the name of a tuned entry starts with an identifier")
    spec = ts.spec
    for r in rows:
        for key in ("number", *(p.key for p in spec.param), *(o.name for o in spec.objective)):
            r[key] = int(r[key]) if key == "number" else float(r[key])
    point = knee(rows, [(o.name, o.direction) for o in spec.objective])
    values = {p.key: point[p.key] for p in spec.param}
    data = base_data(trial_scenario(base_data(ts.scenario), spec, values))
    label = (f"{data['controller']['kind']} + {data['observer']['kind']} observer, "
             f"{data['trigger']['kind']} trigger")
    objectives = ", ".join(f"{o.name} = {point[o.name]:.4g}" for o in spec.objective)
    # the surface: the keys the study tunes and those where it differs from the suite's base
    base = suite.base.get("surface", {})
    surface = {k: v for k, v in data["surface"].items()
               if f"surface.{k}" in values or (k in base and base[k] != v)}
    out = {"label": f"{label}; gains of {study}'s knee, trial {point['number']}",
           **{s: data[s] for s in SECTIONS if s != "surface"}, "surface": surface,
           "source": {"study": study, "trial": point["number"], "point": "knee",
                      "front_size": len(rows), "objectives": objectives,
                      # quoted: a tuned key is dotted, and a bare dotted TOML key nests
                      "values": {f'"{k}"': v for k, v in values.items()},
                      "command": f"etsmc tune {study} --out out/{study} --workers 2"}}
    return f"{entry}@{study}", out


def text(variants: dict[str, dict], suite_version: str, made_by: str) -> str:
    """The TOML text of ``tuned.toml``: one table per variant."""
    header = (f"Tuned variants of etsmc-bench {suite_version}: entries whose gains are the knee "
              "of a shipped tuning study's front\n(etsmc.bench.tuned: each objective scaled to "
              "[0, 1] over the front, the point nearest the ideal one).\n"
              f"Written by: {made_by}\nafter the command in each entry's source. Do not edit "
              "by hand: a changed number is a new suite version.")
    tables = {f'entries."{name}"': data for name, data in variants.items()}
    return toml_text(tables, header)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m etsmc.bench.tuned", description=__doc__
                                 .splitlines()[0])
    ap.add_argument("studies", nargs="+", metavar="DIR:ENTRY",
                    help="a finished study's folder and the name of what it tunes")
    ap.add_argument("--suite-version", default="v1")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"the file to write (default: the version's {TUNED_FILE})")
    args = ap.parse_args(argv)
    variants = {}
    for item in args.studies:
        folder, _, entry = item.rpartition(":")
        if not folder:
            ap.error(f"{item}: expected DIR:ENTRY")
        try:
            name, data = variant(Path(folder), entry, args.suite_version)
        except BenchError as exc:
            print(f"error: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        variants[name] = data
    made_by = "python -m etsmc.bench.tuned --suite-version " + args.suite_version + " " + \
        " ".join(f"out/{d['source']['study']}:{n.split('@')[0]}" for n, d in variants.items())
    out = args.out or Path(str(VERSIONS_ROOT / args.suite_version / TUNED_FILE))
    write_text_atomic(out, text(variants, args.suite_version, made_by))
    for name, data in variants.items():
        s = data["source"]
        print(f"{name}: trial {s['trial']} of {s['front_size']} on the front ({s['objectives']})")
    print(f"-> {out}")


__all__ = ["SECTIONS", "TUNED_FILE", "knee", "main", "text", "variant"]


if __name__ == "__main__":
    main()
