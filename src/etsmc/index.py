"""An index of an output folder: ``index.html`` (static, opens without a server) and
``README.md`` listing what the folder holds.

For each subfolder: every figure (with its title, read from the file's metadata, in plain text
without mathtext, and a link to each of its formats), every table (Markdown heading, or
CSV/Parquet rows and columns), the metrics (the key metrics of each run a ``metrics.json``
holds, named as in :data:`etsmc.metrics.METRICS` and with their units), the diagnostics (one
line per violated condition or finding, as the checks word it), the saved runs (read through
:func:`etsmc.result.load_result`: status, instants and duration, or the one line that says why a
run cannot be read), the animations; for a tuning study (``etsmc tune``), the points of the
Pareto front with their objectives, the reference points and the scenario file of each exported
point; and, at the top, the command and the etsmc version that made the folder.

In a run's folder, a file that the run's record (:data:`etsmc.result.OUTPUTS_FILE`) does not
name is listed apart, under "Files not written by etsmc", never as one of the run's results.

An existing ``README.md`` or ``index.html`` that etsmc did not write (no :data:`MARKER` in its
first line) is never overwritten.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from etsmc.layout import plain
from etsmc.result import ResultError, load_result, recorded_outputs, write_text_atomic

MARKER = "<!-- etsmc output index -->"
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
TABLE_SUFFIXES = (".md", ".csv", ".parquet")
ANIMATION_SUFFIXES = (".gif", ".mp4")
KNOWN = {
    "metrics.json": "metrics (IAE, MAX, settling time, energy (4.9), transmissions, status)",
    "summary.json": "Monte Carlo summary (success rate, quantiles, worst runs)",
    "runs.json": "status, message and diagnostics of every run",
    "analysis.json": "analysis beside the metrics ((3.45), (3.49), channel)",
    "diagnostics.json": "the article's conditions the runs violate",
    "study.json": "the study's settings (for --resume)",
    "reference.json": "the article's gains and today's defaults, scored on the tuning study's "
                      "set",
    "tune.json": "the tuning study's scenario and storage (for --resume)",
    "front.csv": "the Pareto front of the tuning study",
    "trials.csv": "every trial of the tuning study",
    "study.db": "optuna's storage of the tuning study's trials (SQLite)",
    "bench.json": "the benchmark's suite, version, tier and entries (for --resume)",
    "leaderboard.md": "the benchmark's leaderboard and per-task tables",
    "leaderboard.csv": "the benchmark's leaderboard: every entry over all tasks and per task",
}
"""Descriptions of the files etsmc writes under fixed names."""
SKIP = {"README.md", "index.html"}
MAX_LISTED = 24
"""Lines listed per file (violated conditions, runs' metrics; the rest are counted)."""
KEY_METRICS = ("position_error", "max_x", "max_y", "max_theta", "iae", "iae_x", "iae_y",
               "settling_time", "settling_time_x", "settling_time_y", "energy", "energy_applied",
               "time_saturated", "transmissions", "lost")
"""The metrics of :data:`etsmc.metrics.METRICS` the index shows for each run, where a
``metrics.json`` holds them (the per-error IAE and settling time only without their sums)."""
SUMS = {"iae": ("iae_x", "iae_y"), "settling_time": ("settling_time_x", "settling_time_y")}
"""A metric that makes others redundant in the index where it is there."""
OTHER_VALUES = 6
"""Most other numbers shown for a run whose ``metrics.json`` entry is in no metric's place."""


@dataclass
class Entry:
    """One item of the index: a figure (all its formats), a table, a JSON file, a run..."""

    kind: str
    name: str
    files: list[Path]
    text: str = ""
    details: list[str] = field(default_factory=list)


def _png_title(path: Path) -> str:
    try:
        from PIL import Image

        with Image.open(path) as img:
            return str(img.text.get("Title", ""))  # type: ignore[attr-defined]
    except (OSError, ImportError, AttributeError):
        return ""


def _svg_title(path: Path) -> str:
    try:
        match = re.search(r"<dc:title>(.*?)</dc:title>", path.read_text(errors="replace"), re.S)
    except OSError:
        return ""
    return html.unescape(match.group(1)) if match else ""


def _table_text(path: Path) -> str:
    try:
        if path.suffix == ".md":
            for line in path.read_text(errors="replace").splitlines():
                if line.strip():
                    return line.lstrip("#").strip()
            return ""
        if path.suffix == ".csv":
            with open(path, errors="replace") as fh:
                header = fh.readline().strip()
                rows = sum(1 for _ in fh)
            return f"{rows} rows; columns: {_short(header.replace(',', ', '))}"
        import pyarrow.parquet as pq

        meta = pq.read_metadata(path)
        return f"{meta.num_rows} rows, {meta.num_columns} columns (Parquet)"
    except (OSError, ImportError, ValueError):
        return ""


def _short(text: str, n: int = 160) -> str:
    return text if len(text) <= n else text[:n - 3] + "..."


def _number(v: float | int | None, unit: str = "") -> str:
    if v is None:
        return "undefined"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    text = str(v) if isinstance(v, int) else f"{v:.4g}"
    return f"{text} {unit}" if unit else text


def _at(node: dict, path: tuple[str, ...]):
    for part in path:
        if not isinstance(node, dict) or part not in node:
            return _MISSING
        node = node[part]
    return node


_MISSING = object()


def _metric_values(node: dict) -> dict:
    """``{metric key: value}`` of the :data:`KEY_METRICS` that ``node`` holds at their place in
    ``metrics.json`` (:attr:`etsmc.metrics.Metric.json`), or under their key or an alias of it
    (``events``: ``transmissions``)."""
    from etsmc.metrics import ALIASES, BY_KEY

    found = {}
    for key in KEY_METRICS:
        v = _at(node, BY_KEY[key].json)
        if v is _MISSING:
            names = [key, *(a for a, k in ALIASES.items() if k == key)]
            v = next((node[n] for n in names if not isinstance(node.get(n, {}), dict)
                      and n in node), _MISSING)
        if v is not _MISSING and (v is None or isinstance(v, (int, float))):
            found[key] = v
    if found.get("time_saturated") == 0:  # nothing saturated: the applied energy is the same
        found.pop("time_saturated")
        found.pop("energy_applied", None)
    for total, parts in SUMS.items():
        if total in found:
            for k in parts:
                found.pop(k, None)
    return found


def _leaves(node: dict, prefix: str = "") -> list[tuple[str, float]]:
    out = []
    for k, v in node.items():
        if isinstance(v, dict):
            out += _leaves(v, f"{prefix}{k}.")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((f"{prefix}{k}", v))
    return out


def _runs(node, path: tuple[str, ...] = (), depth: int = 4) -> list[tuple[str, dict]]:
    """``[(run name, its metrics node)]`` of a ``metrics.json``: the folder's own run, or each
    entry (``case1/proposed``, ``boundary_layer/nath_et``) that holds a metric."""
    if not isinstance(node, dict) or depth < 0:
        return []
    if _metric_values(node):
        return [("/".join(path), node)]
    out = []
    for k, v in node.items():
        if k != "diagnostics":
            out += _runs(v, (*path, str(k)), depth - 1)
    return out


def metric_lines(data: dict) -> list[str]:
    """One line per run of a ``metrics.json``: its status, its key metrics with their units (the
    names of :data:`etsmc.metrics.METRICS`), then, for an entry written in another layout, its
    other numbers as they are (their unit is not known here)."""
    from etsmc.metrics import BY_KEY

    lines = []
    for name, node in _runs(data):
        parts = [f"{k} {_number(v, BY_KEY[k].unit)}" for k, v in _metric_values(node).items()]
        others = _other_numbers(node)
        parts += [f"{k} {_number(v)}" for k, v in others[:OTHER_VALUES]]
        if len(others) > OTHER_VALUES:
            parts.append(f"and {len(others) - OTHER_VALUES} more")
        status = node.get("status")
        lines.append(f"{name or 'this run'}: "
                     + (f"status {status}; " if isinstance(status, str) else "")
                     + ", ".join(parts))
    return lines


def _other_numbers(node: dict) -> list[tuple[str, float]]:
    """The numbers of a run's entry under a key that is no metric's place in ``metrics.json``
    (an experiment's own layout, such as Experiment 2's ``max_abs_error``), by dotted path."""
    from etsmc.metrics import ALIASES, BY_KEY

    known = {m.json[0] for m in BY_KEY.values()} | set(BY_KEY) | set(ALIASES)
    return [(k, v) for k, v in _leaves(node) if k.split(".")[0] not in known]


def diagnostic_lines(data) -> list[str]:
    """One line per violated condition and per finding of a ``metrics.json``, ``runs.json`` or
    ``diagnostics.json``, as the checks word them (prefixed by the run where the file holds
    several); repeated lines once."""
    lines: list[str] = []

    def text(item) -> str:
        if isinstance(item, dict):
            return str(item.get("warning") or item.get("message") or
                       "; ".join(f"{k} {v}" for k, v in item.items()))
        return str(item)

    def walk(node, path: tuple[str, ...], depth: int = 4) -> None:
        if not isinstance(node, dict) or depth < 0:
            return
        head = f"{'/'.join(path)}: " if path else ""
        lines.extend(head + text(v) for v in node.get("violated") or [])
        diag = node.get("diagnostics")
        if isinstance(diag, dict):
            lines.extend(head + text(v) for v in diag.get("violated") or [])
            lines.extend(head + text(v) for v in diag.get("run") or [])
        for k, v in node.items():
            if k not in ("diagnostics", "violated") and isinstance(v, dict):
                walk(v, (*path, str(k)), depth - 1)

    walk(data, ())
    return list(dict.fromkeys(lines))


def _listed(entry: Entry, lines: list[str]) -> None:
    entry.details += lines[:MAX_LISTED]
    if len(lines) > MAX_LISTED:
        entry.details.append(f"... and {len(lines) - MAX_LISTED} more")


def _objectives(head: list[str]) -> list[int]:
    """Columns of a tuning study's ``trials.csv`` / ``front.csv`` that are its objectives: those
    between the parameters (dotted keys) and ``feasible``."""
    if "feasible" not in head:
        return []
    return [i for i, k in enumerate(head[:head.index("feasible")])
            if k not in ("number", "state") and "." not in k]


def _csv_rows(path: Path) -> list[list[str]]:
    import csv

    try:
        with open(path, errors="replace", newline="") as fh:
            return list(csv.reader(fh))
    except OSError:
        return []


def _objective(name: str, value) -> str | None:
    """``"mean_transmissions 1659"``, ``"max_position_error 0.004486 m"``: an objective's value
    with its metric's unit, or ``None`` for a value that is no number."""
    from etsmc.metrics import metric

    try:
        value = float(value)
        unit = metric(name.partition("_")[2]).unit
    except (KeyError, TypeError, ValueError):
        return None
    return f"{name} {_number(value, unit)}"


def _front_lines(path: Path) -> list[str]:
    """The points of a tuning study's ``front.csv``: trial and objectives with their units."""
    rows = _csv_rows(path)
    if not rows or "number" not in rows[0]:
        return []
    head, cols = rows[0], _objectives(rows[0])
    return [f"trial {r[head.index('number')]}: "
            + ", ".join(t for i in cols if i < len(r) and (t := _objective(head[i], r[i])))
            for r in rows[1:] if len(r) == len(head)]


def _reference_lines(path: Path, data: dict) -> list[str]:
    """The reference points of a tuning study (``reference.json``): feasible or the constraints
    they miss and by how much, and their objectives (named by the study's ``trials.csv``)."""
    rows = _csv_rows(path.with_name("trials.csv")) or _csv_rows(path.with_name("front.csv"))
    names = [rows[0][i] for i in _objectives(rows[0])] if rows else []
    lines = []
    for name, ref in data.items():
        if not isinstance(ref, dict):
            continue
        bad = [f"{k} by {_number(v)}" for k, v in (ref.get("margins") or {}).items()
               if isinstance(v, (int, float)) and v > 0]
        values = ref.get("values") if isinstance(ref.get("values"), list) else []
        parts = [t for n, v in zip(names, values, strict=False) if (t := _objective(n, v))]
        lines.append(f"{name}: " + ("feasible" if not bad else "infeasible (misses "
                                    + ", ".join(bad) + ")")
                     + ("; " + ", ".join(parts) if parts else ""))
    return lines


def _json_entry(path: Path) -> Entry:
    entry = Entry("metrics", path.name, [path], KNOWN.get(path.name, "JSON"))
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        entry.text += " (unreadable)"
        return entry
    if not isinstance(data, dict):
        return entry
    if path.name == "diagnostics.json" or "violated" in data:
        entry.kind = "diagnostics"
    if path.name not in KNOWN:
        entry.text = "keys: " + _short(", ".join(map(str, data)))
    if path.name == "reference.json":
        _listed(entry, _reference_lines(path, data))
        return entry
    runs = metric_lines(data) if path.name != "runs.json" else []
    _listed(entry, runs)
    violated = diagnostic_lines(data)
    if violated:
        entry.text += f"; {len(violated)} violated condition(s) or finding(s)"
        _listed(entry, violated)
    elif entry.kind == "diagnostics":
        entry.text += "; no violated condition"
    return entry


def _toml_entry(path: Path) -> Entry:
    """A scenario file (a tuned point of ``points/``): its description."""
    import tomllib

    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return Entry("other", path.name, [path], "scenario file (unreadable)")
    what = data.get("description") if isinstance(data.get("description"), str) else ""
    return Entry("scenario", path.name, [path],
                 "scenario file" + (f": {_short(what)}" if what else ""))


def _run_entry(npz: Path) -> Entry:
    """A saved run (``STEM.npz`` + ``STEM.json``), described from the validated run."""
    sidecar = npz.with_suffix(".json")
    files = [npz, sidecar] if sidecar.exists() else [npz]
    try:
        res = load_result(npz.parent, npz.stem)
    except ResultError as exc:  # listed, not fatal: the index describes whatever the folder holds
        text = str(exc).removeprefix(f"{npz.parent}{os.sep}")
        return Entry("run", npz.stem, files, f"saved run that cannot be read: {text}")
    span = float(res.t[-1] - res.t[0])
    return Entry("run", npz.stem, files,
                 f"saved run: {res.status}, {len(res.t)} instants of {res.dt:g} s ({span:g} s); "
                 "NPZ arrays + JSON sidecar (etsmc export turns it into CSV or Parquet)")


def scan(directory: Path) -> dict[str, list[Entry]]:
    """``{subfolder: [Entry]}`` of everything in ``directory`` (``"."`` for the folder itself);
    a ``chunks/`` folder is one entry."""
    groups: dict[str, list[Entry]] = {}
    folders = [directory, *sorted(p for p in directory.rglob("*") if p.is_dir()
                                  and "chunks" not in p.relative_to(directory).parts
                                  and not any(s.startswith(".") for s in
                                              p.relative_to(directory).parts))]
    for folder in folders:
        rel = folder.relative_to(directory).as_posix()
        files = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")
                       and not (folder == directory and p.name in SKIP))
        entries: list[Entry] = []
        stems: dict[str, list[Path]] = {}
        for p in files:
            if p.suffix in FIGURE_SUFFIXES:
                stems.setdefault(p.stem, []).append(p)
        for stem, paths in stems.items():
            paths.sort(key=lambda p: FIGURE_SUFFIXES.index(p.suffix))
            title = next((t for t in (_png_title(p) if p.suffix == ".png" else
                                      _svg_title(p) if p.suffix == ".svg" else ""
                                      for p in paths) if t), "")
            entries.append(Entry("figure", stem, paths, plain(title)))
        npz = {p.stem for p in files if p.suffix == ".npz"}
        for p in files:
            if p.suffix in FIGURE_SUFFIXES:
                continue
            if p.suffix == ".npz" or (p.suffix == ".json" and p.stem in npz):
                if p.suffix == ".npz":
                    entries.append(_run_entry(p))
            elif p.suffix in TABLE_SUFFIXES:
                entry = Entry("table", p.name, [p], _table_text(p))
                if p.name == "front.csv":
                    entry.text = f"{KNOWN[p.name]}: {entry.text}"
                    _listed(entry, _front_lines(p))
                entries.append(entry)
            elif p.suffix == ".toml":
                entries.append(_toml_entry(p))
            elif p.suffix == ".json":
                entries.append(_json_entry(p))
            elif p.suffix in ANIMATION_SUFFIXES:
                entries.append(Entry("animation", p.name, [p], "animation of a run"))
            else:
                entries.append(Entry("other", p.name, [p], KNOWN.get(p.name, "")))
        recorded = recorded_outputs(folder)
        if recorded is not None:  # a run's folder: what its record does not name is not the run's
            for e in entries:
                if any(p.relative_to(folder).as_posix() not in recorded for p in e.files):
                    e.kind = "foreign"
        if (folder / "chunks").is_dir():
            n = sum(1 for _ in (folder / "chunks").iterdir())
            entries.append(Entry("other", "chunks/", [folder / "chunks"],
                                 f"{n} chunk files of the study (kept for --resume)"))
        if entries:
            groups[rel] = entries
    return groups


KINDS = (("figure", "Figures"), ("table", "Tables"), ("metrics", "Metrics"),
         ("diagnostics", "Diagnostics"), ("run", "Saved runs"), ("scenario", "Scenario files"),
         ("animation", "Animations"), ("other", "Other files"),
         ("foreign", "Files not written by etsmc (not part of these results)"))


def _markdown(directory: Path, groups: dict, header: dict) -> str:
    lines = [MARKER, f"# {header['title']}", "",
             f"Made by `{header['command']}` with etsmc {header['version']} on {header['date']}.",
             "Open `index.html` for the same list with the figures shown.", ""]
    for rel, entries in groups.items():
        lines += [f"## {'This folder' if rel == '.' else rel + '/'}", ""]
        for kind, heading in KINDS:
            items = [e for e in entries if e.kind == kind]
            if not items:
                continue
            lines += [f"### {heading}", ""]
            for e in items:
                links = ", ".join(f"[{p.suffix.lstrip('.') or p.name}]"
                                  f"(<{p.relative_to(directory).as_posix()}>)" for p in e.files)
                desc = f": {e.text}" if e.text else ""
                lines.append(f"- **{e.name}** ({links}){desc}")
                lines += [f"  - {d}" for d in e.details]
            lines.append("")
    return "\n".join(lines)


def _html(directory: Path, groups: dict, header: dict) -> str:
    esc = html.escape
    out = [MARKER, "<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
           f"<title>{esc(header['title'])}</title><style>",
           "body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}",
           ".fig{display:inline-block;width:23em;vertical-align:top;margin:0 1em 1em 0}",
           ".fig img{width:100%;border:1px solid #ccc}code{background:#f4f4f4}",
           "</style></head><body>", f"<h1>{esc(header['title'])}</h1>",
           f"<p>Made by <code>{esc(header['command'])}</code> with etsmc "
           f"{esc(header['version'])} on {esc(header['date'])}.</p>"]
    board = directory / "leaderboard.csv"
    if board.is_file():  # a benchmark's folder: its leaderboard first (the rows over all tasks)
        rows = [r for r in _csv_rows(board) if r and r[2] in ("task", "all")]
        out.append("<h2>Leaderboard</h2><table border='1' cellspacing='0' cellpadding='3'>")
        out += ["<tr>" + "".join(f"<{tag}>{esc(c)}</{tag}>" for c in r[3:]) + "</tr>"
                for tag, r in (("th" if i == 0 else "td", r) for i, r in enumerate(rows))]
        out.append("</table><p>Per-task tables: <a href='leaderboard.md'>leaderboard.md</a>.</p>")
    for rel, entries in groups.items():
        out.append(f"<h2>{esc('This folder' if rel == '.' else rel + '/')}</h2>")
        for kind, heading in KINDS:
            items = [e for e in entries if e.kind == kind]
            if not items:
                continue
            out.append(f"<h3>{heading}</h3>")
            if kind != "figure":
                out.append("<ul>")
            for e in items:
                links = " ".join(f"<a href='{esc(p.relative_to(directory).as_posix())}'>"
                                 f"{esc(p.suffix.lstrip('.') or p.name)}</a>" for p in e.files)
                if kind == "figure":
                    shown = next((p for p in e.files if p.suffix in (".png", ".svg")), None)
                    img = (f"<img src='{esc(shown.relative_to(directory).as_posix())}' "
                           f"alt='{esc(e.text or e.name)}' loading='lazy'>" if shown else "")
                    out.append(f"<div class='fig'>{img}<br><b>{esc(e.name)}</b> {links}<br>"
                               f"{esc(e.text)}</div>")
                    continue
                details = "".join(f"<li>{esc(d)}</li>" for d in e.details)
                out.append(f"<li><b>{esc(e.name)}</b> {links} {esc(e.text)}"
                           + (f"<ul>{details}</ul>" if details else "") + "</li>")
            if kind != "figure":
                out.append("</ul>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _writable(path: Path) -> bool:
    if not path.exists():
        return True
    try:
        with open(path, errors="replace") as fh:
            return fh.readline().strip() == MARKER
    except OSError:
        return False


def write_index(directory: str | Path, command: str = "etsmc",
                title: str | None = None) -> list[Path]:
    """Write ``index.html`` and ``README.md`` into ``directory``; return those written (a file
    of the same name that etsmc did not write is left alone)."""
    from etsmc import __version__

    directory = Path(directory)
    header = {"title": title or f"etsmc output: {directory.resolve().name}", "command": command,
              "version": __version__,
              "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")}
    groups = scan(directory)
    written = []
    for name, render in (("README.md", _markdown), ("index.html", _html)):
        path = directory / name
        if _writable(path):
            write_text_atomic(path, render(directory, groups, header))
            written.append(path)
    return written
