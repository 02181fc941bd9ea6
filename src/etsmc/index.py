"""An index of an output folder: ``index.html`` (static, opens without a server) and
``README.md`` listing what the folder holds.

For each subfolder: every figure (with its title, read from the file's metadata, and a link to
each of its formats), every table (Markdown heading, or CSV/Parquet rows and columns), the
metrics and the diagnostics (the violated conditions, counted and listed), the saved runs (read
through :func:`etsmc.result.load_result`: status, instants and duration, or the one line that
says why a run cannot be read), the animations; and, at the top, the command and the etsmc version that made the folder.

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

from etsmc.result import ResultError, load_result, write_text_atomic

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
}
"""Descriptions of the files etsmc writes under fixed names."""
SKIP = {"README.md", "index.html"}
MAX_LISTED = 8
"""Violated conditions listed per file (the rest are counted)."""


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


def _json_entry(path: Path) -> Entry:
    entry = Entry("metrics", path.name, [path], KNOWN.get(path.name, "JSON"))
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        entry.text += " (unreadable)"
        return entry
    violated: list = []
    if isinstance(data, dict):
        if path.name == "diagnostics.json" or "violated" in data:
            entry.kind = "diagnostics"
            violated = list(data.get("violated") or [])
        diag = data.get("diagnostics")
        if isinstance(diag, dict):
            violated += list(diag.get("violated") or [])
            violated += [d.get("message", str(d)) for d in diag.get("run") or []
                         if isinstance(d, dict)]
        if path.name not in KNOWN:
            entry.text = "keys: " + _short(", ".join(map(str, data)))
    if violated:
        entry.details = [str(v) for v in violated[:MAX_LISTED]]
        if len(violated) > MAX_LISTED:
            entry.details.append(f"... and {len(violated) - MAX_LISTED} more")
        entry.text += f"; {len(violated)} violated condition(s)"
    elif entry.kind == "diagnostics":
        entry.text += "; no violated condition"
    return entry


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
            entries.append(Entry("figure", stem, paths, title))
        npz = {p.stem for p in files if p.suffix == ".npz"}
        for p in files:
            if p.suffix in FIGURE_SUFFIXES:
                continue
            if p.suffix == ".npz" or (p.suffix == ".json" and p.stem in npz):
                if p.suffix == ".npz":
                    entries.append(_run_entry(p))
            elif p.suffix in TABLE_SUFFIXES:
                entries.append(Entry("table", p.name, [p], _table_text(p)))
            elif p.suffix == ".json":
                entries.append(_json_entry(p))
            elif p.suffix in ANIMATION_SUFFIXES:
                entries.append(Entry("animation", p.name, [p], "animation of a run"))
            else:
                entries.append(Entry("other", p.name, [p]))
        if (folder / "chunks").is_dir():
            n = sum(1 for _ in (folder / "chunks").iterdir())
            entries.append(Entry("other", "chunks/", [folder / "chunks"],
                                 f"{n} chunk files of the study (kept for --resume)"))
        if entries:
            groups[rel] = entries
    return groups


KINDS = (("figure", "Figures"), ("table", "Tables"), ("metrics", "Metrics"),
         ("diagnostics", "Diagnostics"), ("run", "Saved runs"), ("animation", "Animations"),
         ("other", "Other files"))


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
