"""The results of a tuning study: every trial as a table, the Pareto front as a table and a
figure, and a ready scenario file for points of the front.

Files in the study's folder:

- ``trials.csv``: every trial (number, state, parameters, objective values, feasibility, total
  constraint violation, each margin, each metric's mean and max over the robustness set);
- ``front.csv`` / ``front.md``: the feasible, non-dominated trials, sorted by the first
  objective, with the scenario's own values ("article") and today's defaults beside them;
- ``front.png``: the objectives of every trial, the front, the article's and the default point;
- ``points/front_NN.toml``: the scenario of each exported point (``[tune] export`` of them,
  spread along the front), whose checked rows hold (on it and on each run of the robustness
  set);
- ``reference.json``: the article's and the default point, scored on the same set.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import numpy as np

from etsmc.result import write_text_atomic
from etsmc.tuning.spec import TuneSpec


def trial_rows(trials: list, spec: TuneSpec) -> list[dict]:
    """One record per trial (optuna's ``FrozenTrial``; the ones a study's tables show,
    :meth:`etsmc.tuning.storage.View.reported`)."""
    rows = []
    for t in trials:
        margins = t.user_attrs.get("margins", {})
        violation = float(sum(max(v, 0.0) for v in margins.values())) if margins else math.nan
        row = {"number": t.number, "state": t.state.name,
               **{p.key: t.params.get(p.key, math.nan) for p in spec.param}}
        for obj, v in zip(spec.objective, t.values or [math.nan] * len(spec.objective),
                          strict=True):
            row[obj.name] = _unclip(v)
        row["feasible"] = bool(t.state.name == "COMPLETE" and margins and violation == 0.0)
        row["violation"] = violation
        row.update({f"margin:{k}": v for k, v in margins.items()})
        summ = t.user_attrs.get("summary", {})
        row.update({k: (math.nan if v is None else v) for k, v in summ.items()})
        rows.append(row)
    return rows


def _unclip(v: float) -> float:
    return math.copysign(math.inf, v) if abs(v) >= 1e300 else v


def pareto(rows: list[dict], spec: TuneSpec) -> list[dict]:
    """The feasible trials no other feasible trial dominates, sorted by the first objective."""
    feas = [r for r in rows if r["feasible"]]
    sign = [1.0 if o.direction == "minimize" else -1.0 for o in spec.objective]
    pts = np.array([[s * r[o.name] for s, o in zip(sign, spec.objective, strict=True)]
                    for r in feas]).reshape(len(feas), len(spec.objective))
    front = []
    for i, r in enumerate(feas):
        dominated = np.any(np.all(pts <= pts[i], axis=1) & np.any(pts < pts[i], axis=1))
        duplicate = any(np.array_equal(pts[j], pts[i]) for j in range(i))
        if not dominated and not duplicate:
            front.append(r)
    return sorted(front, key=lambda r: r[spec.objective[0].name])


def closest(rows: list[dict], n: int = 3) -> list[dict]:
    """The complete trials nearest to feasibility (smallest total violation)."""
    done = [r for r in rows if r["state"] == "COMPLETE" and math.isfinite(r["violation"])]
    return sorted(done, key=lambda r: r["violation"])[:n]


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if isinstance(v, int):
        return str(v)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.4g}"


def front_table(front: list[dict], spec: TuneSpec, reference: dict | None = None,
                markdown: bool = True) -> str:
    """The front as a Markdown (or plain) table: trial, parameters, objectives, finished and
    success rates; the reference points last."""
    cols = ["trial", *[p.key for p in spec.param], *[o.name for o in spec.objective],
            "success"]
    lines = ["| " + " | ".join(cols) + " |", "|---" * len(cols) + "|"]

    def line(label, params, values, success):
        cells = [label, *[_fmt(params[p.key]) for p in spec.param],
                 *[_fmt(v) for v in values], _fmt(success)]
        lines.append("| " + " | ".join(cells) + " |")

    for r in front:
        line(str(r["number"]), r, [r[o.name] for o in spec.objective], r.get("success"))
    for name, ref in (reference or {}).items():
        ok = all(v <= 0.0 for v in ref["margins"].values())
        line(f"{name}{'' if ok else ' (infeasible)'}", ref["params"],
             [_unclip(v) for v in ref["values"]], ref["summary"].get("success"))
    text = "\n".join(lines) + "\n"
    if markdown:
        return text
    return text.replace("|---", "+---")


def write_csv(path: Path, rows: list[dict]) -> None:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for r in rows:
        w.writerow([_csv(r.get(k, "")) for k in keys])
    write_text_atomic(path, buf.getvalue())


def _csv(v):
    if isinstance(v, float):
        return repr(v)
    return v


# --------------------------------------------------------------------------- scenario files

def toml_text(data: dict, header: str = "") -> str:
    """A scenario's plain data as TOML (sections as tables, nested tables inline)."""
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict)}
    for k, v in scalars.items():
        if v is not None:
            lines.append(f"{k} = {_toml(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {_toml(vv)}" for kk, vv in v.items() if vv is not None]
    return "\n".join(lines) + "\n"


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items() if x is not None) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")


def spread(front: list[dict], n: int) -> list[dict]:
    """At most ``n`` points of the front, evenly spread along it (its ends included)."""
    if len(front) <= n:
        return front
    idx = sorted({int(round(i)) for i in np.linspace(0, len(front) - 1, n)})
    return [front[i] for i in idx]


def export_points(out: Path, ts, front: list[dict]) -> list[Path]:
    """``points/front_NN.toml`` for the spread points of the front; each is re-read and
    re-checked (its constrained rows must hold)."""
    from etsmc.checks import check
    from etsmc.config import parse_scenario
    from etsmc.tuning.objectives import check_margins
    from etsmc.tuning.scenario import base_data, trial_scenario

    spec = ts.spec
    folder = out / "points"
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("front_*.toml"):
        old.unlink()
    data = base_data(ts.scenario)
    written = []
    for i, r in enumerate(spread(front, spec.export)):
        values = {p.key: r[p.key] for p in spec.param}
        sc = trial_scenario(data, spec, values)
        plain = base_data(sc)
        plain["name"] = f"{ts.scenario.name}_front_{i:02d}"
        plain["description"] = (f"{ts.scenario.name} tuned (trial {r['number']}): "
                                + ", ".join(f"{o.name} = {r[o.name]:.4g}" for o in spec.objective))
        header = (f"Tuned by 'etsmc tune' from {ts.source}: trial {r['number']} of the front.\n"
                  + "".join(f"{k} = {values[p.key]!r}\n" for p in spec.param for k in p.keys)
                  + "".join(f"{o.name} = {r[o.name]:.6g} over {spec.runs} run(s)\n"
                            for o in spec.objective)
                  + ("Rows of 'etsmc check' that hold here and on each run of the robustness "
                     f"set (the study's constraints): {', '.join(spec.checks)}\n"
                     if spec.checks else ""))
        path = folder / f"front_{i:02d}.toml"
        text = toml_text(plain, header)
        again = parse_scenario(text, source=str(path))
        bad = [k for k, v in check_margins(spec, check(again)).items() if v > 0.0]
        if bad:  # cannot happen for a feasible trial; never ship a file that says otherwise
            raise RuntimeError(f"{path}: exported point violates {', '.join(bad)}")
        write_text_atomic(path, text)
        written.append(path)
    return written


# --------------------------------------------------------------------------- figure

def front_figure(path: Path, rows: list[dict], front: list[dict], spec: TuneSpec,
                 reference: dict, title: str) -> None:
    """The objectives of every trial, the feasible ones and the front, each point of the front
    labelled with its trial number, and the reference points (the article's gains, today's
    defaults) marked and named; one panel per pair of the first three objectives, double
    column (:mod:`etsmc.plots`' journal style). ``title`` goes into the file's metadata."""
    from etsmc import plots

    with plots.plt.rc_context(plots.RC):  # the journal style: text sizes are fixed when made
        plots.save(_front(plots, rows, front, spec, reference, title), path)


def _front(plots, rows: list[dict], front: list[dict], spec: TuneSpec, reference: dict,
           title: str):
    """The figure of :func:`front_figure`."""
    from etsmc.layout import PointLabel, label_points

    names = [o.name for o in spec.objective]
    pairs = [(0, 1)] if len(names) == 2 else [(0, 1), (0, 2), (1, 2)][:max(1, len(names))]
    if len(names) == 1:
        pairs = [(0, 0)]
    fig, axes = plots.new_figure("double", (3.0, 3.4 if len(pairs) == 1 else 2.8), 1,
                                 len(pairs), squeeze=False)
    done = [r for r in rows if r["state"] == "COMPLETE"]
    feas = [r for r in done if r["feasible"]]
    color = plots.SCHEMES["proposed"].color
    marks = _reference_marks(reference, names)
    handles: dict[str, object] = {}
    pending = []
    for ax, (i, j) in zip(axes[0], pairs, strict=True):
        a, b = names[i], names[j] if j != i else "number"

        def xy(rs, a=a, b=b):
            return (np.array([r[a] for r in rs], float), np.array([r[b] for r in rs], float))

        x, y = xy([r for r in done if not r["feasible"]])
        handles["infeasible trial"], = ax.plot(x, y, "x", color="0.6", ms=3, mew=0.6)
        x, y = xy([r for r in feas if r not in front])
        handles["feasible trial"], = ax.plot(x, y, ".", color=color, alpha=0.45, ms=4)
        x, y = xy(front)
        handles["Pareto front (trial number)"], = ax.plot(x, y, "o-", color=color, ms=4.5,
                                                          lw=1.0, zorder=5)
        notes = [PointLabel(float(xi), float(yi), str(r["number"]), color)
                 for xi, yi, r in zip(x, y, front, strict=True)]
        for text, vals, ok, marker in marks:
            rx, ry = vals[a], vals.get(b, 0.0)
            if not (math.isfinite(rx) and math.isfinite(ry)):
                continue
            handles[text], = ax.plot([rx], [ry], marker, color="#D55E00",
                                     ms=10 if marker == "*" else 6, mew=1.0, zorder=6,
                                     mfc="#D55E00" if ok else "none")
            notes.append(PointLabel(rx, ry, text.split(" (")[0], "#D55E00"))
        for axis, vals in (("x", [r[a] for r in done]), ("y", [r[b] for r in done])):
            v = np.array([q for q in vals if np.isfinite(q) and q > 0], float)
            if v.size and v.min() > 0 and v.max() / v.min() > 30:
                (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
        ax.set_xlabel(_label(a, spec))
        ax.set_ylabel(_label(b, spec))
        ax.grid(alpha=0.3)
        ax.set_axisbelow(True)
        pending.append((ax, notes))
    plots.legend(fig, list(handles.values()), list(handles))
    plots.set_title(fig, plots.escape(title))
    for ax, notes in pending:  # once every panel and the legend are there: the layout holds
        label_points(ax, notes)
    return fig


def _reference_marks(reference: dict, names: list[str]) -> list[tuple]:
    """``(legend text, {objective: value}, feasible, marker)`` of each reference point; points
    at the same place (the article's gains are today's defaults) are one mark named by all."""
    marks: list[list] = []
    for (name, ref), marker in zip(reference.items(), ("*", "D"), strict=False):
        vals = {k: _unclip(v) for k, v in zip(names, ref["values"], strict=True)}
        ok = all(v <= 0.0 for v in ref["margins"].values())
        same = next((m for m in marks if m[1] == vals and m[2] == ok), None)
        if same is not None:
            same[0] = f"{same[0]} = {name}"
            continue
        marks.append([name, vals, ok, marker])
    return [(f"{m[0]}{'' if m[2] else ' (infeasible)'}", m[1], m[2], m[3]) for m in marks]


def _label(name: str, spec: TuneSpec | None = None) -> str:
    """An objective's axis label: its metric's label (:mod:`etsmc.metrics`' registry, mathtext
    with its unit) and the statistic over the robustness set, or ``trial number``."""
    from etsmc.metrics import metric

    if name == "number":
        return "trial number"
    obj = next((o for o in (spec.objective if spec else ()) if o.name == name), None)
    stat, key = (obj.stat, obj.metric) if obj else name.split("_", 1)
    axis = metric(key).axis
    head, sep, unit = axis.rpartition(" (") if axis.endswith(")") else (axis, "", "")
    if len(head) > LABEL_CHARS:  # a formula after the words: the words alone fit the panel
        head = re.sub(r"\s+\$[^$]*\$$", "", head)
    return f"{head}, {stat} over the set" + (f" ({unit}" if sep else "")


LABEL_CHARS = 32
"""Longest metric name (mathtext source) an axis of the front figure shows with its formula."""


__all__ = ["closest", "export_points", "front_figure", "front_table", "pareto", "toml_text",
           "trial_rows", "write_csv"]
