"""Markdown and CSV tables of our metrics beside the article's."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from etsmc.metrics import ERROR_NAMES
from etsmc.result import write_text_atomic

LABELS = {"proposed": "Proposed controller", "fsmc_do1": "FSMC+Do1", "fc_do2": "FC+Do2"}
UNITS = {"E_x": "m", "E_y": "m", "E_theta": "rad"}


def fmt(x: float | None, digits: int = 4) -> str:
    """Compact number: ``-`` for missing, ``nan`` kept visible."""
    if x is None:
        return "-"
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    if x != 0 and (abs(x) < 1e-2 or abs(x) >= 1e4):
        return f"{x:.2e}"
    return f"{x:.{digits}g}"


def csv_text(rows: list[dict]) -> str:
    """``rows`` (dicts with the same keys) as CSV text, a header first."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def markdown_rows(rows: list[dict], keys: list[str] | None = None) -> str:
    """``rows`` as a Markdown table of ``keys`` (all of the first row's by default); numbers
    through :func:`fmt`."""
    keys = keys or list(rows[0])
    return ("| " + " | ".join(keys) + " |\n" + "|---" * len(keys) + "|\n"
            + "".join("| " + " | ".join(r[k] if isinstance(r[k], str) else fmt(r[k])
                                        for k in keys) + " |\n" for r in rows))


def comparison_rows(ours: dict, article: dict) -> list[dict]:
    """One row per (error, controller): ours and the article's IAE, MAX, settling time, energy."""
    rows = []
    for err in ERROR_NAMES:
        for ctrl, m in ours.items():
            a = article.get(ctrl, {})
            rows.append({
                "error": err, "controller": ctrl,
                "iae": m[err]["iae"], "iae_article": a.get(err, {}).get("iae"),
                "max": m[err]["max"], "max_article": a.get(err, {}).get("max"),
                "settling_time": m[err]["settling_time"],
                "settling_time_article": a.get(err, {}).get("settling_time"),
                "energy": m["energy"] if err == "E_x" else None,
                "energy_article": a.get("energy") if err == "E_x" else None,
            })
    return rows


def markdown_table(rows: list[dict], title: str, notes: str) -> str:
    head = ("| Error | Controller | IAE (ours) | IAE (article) | MAX (ours) | MAX (article) | "
            "Settling time, s (ours) | (article) | Energy (ours) | (article) |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n")
    body = ""
    for r in rows:
        u = UNITS[r["error"]]
        body += (f"| {r['error']} | {LABELS.get(r['controller'], r['controller'])} | "
                 f"{fmt(r['iae'])} {u}·s | {fmt(r['iae_article'])} | {fmt(r['max'])} {u} | "
                 f"{fmt(r['max_article'])} | {fmt(r['settling_time'])} | "
                 f"{fmt(r['settling_time_article'])} | {fmt(r['energy'])} | "
                 f"{fmt(r['energy_article'])} |\n")
    return f"## {title}\n\n{head}{body}\n{notes}\n"


def write_tables(rows: list[dict], directory: Path, stem: str, title: str, notes: str) -> None:
    """Write ``stem.md`` and ``stem.csv`` atomically."""
    write_text_atomic(directory / f"{stem}.md", markdown_table(rows, title, notes))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
    write_text_atomic(directory / f"{stem}.csv", buf.getvalue())


ABLATION_FIELDS = ("E_x.iae", "E_x.max", "E_x.settling_time", "E_y.iae", "E_y.max",
                   "E_y.settling_time", "E_theta.iae", "E_theta.max", "E_theta.settling_time",
                   "energy", "tv_v", "tv_omega", "est_err_1", "est_err_2", "tv_dhat_1",
                   "tv_dhat_2", "status")


def _field(entry: dict, name: str):
    node = entry
    for key in name.split("."):
        node = node[key]
    return node


def write_ablation(ablation: dict, directory: Path) -> None:
    """``ablation.md`` / ``ablation.csv``: every controller with every observer, both cases."""
    text = ["# Experiment 1 ablation: every controller with every observer\n\n"
            "Same scenarios, step and metric definitions as Tables 2-3. `tv_v`, `tv_omega`: total "
            "variation per second of the command over t >= 30 s (chattering); `est_err_i`: max "
            "|d_i - d_hat_i| over t >= 30 s; `tv_dhat_i`: total variation per second of the "
            "estimate (the observer's own chattering). `fsmc_bl`: FSMC "
            "with the proposed controller's boundary layer (width 0.05) in place of `sign`.\n"]
    rows = []
    for case, entries in ablation.items():
        text.append(f"\n## {case}\n\n| controller+observer | " + " | ".join(ABLATION_FIELDS)
                    + " |\n" + "|---" * (len(ABLATION_FIELDS) + 1) + "|\n")
        for label, entry in entries.items():
            vals = [_field(entry, f) for f in ABLATION_FIELDS]
            text.append(f"| {label} | " + " | ".join(v if isinstance(v, str) else fmt(v)
                                                       for v in vals) + " |\n")
            rows.append({"case": case, "variant": label,
                         **{f: _field(entry, f) for f in ABLATION_FIELDS}})
    write_text_atomic(directory / "ablation.md", "".join(text))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(directory / "ablation.csv", buf.getvalue())
