"""The leaderboard of a benchmark: one row per entry, a column per metric, per-task tables, the
mean rank over tasks, and two figures.

Definitions (``docs/bench.md``):

- a **run** is one pose of one task; it is **finished** when its status is ok or degraded
  (:data:`etsmc.montecarlo.FINISHED`), **degraded** when :func:`etsmc.checks.judge` finds it broken
  down, **diverged** otherwise (non-finite, beyond ``max_error``, a singular controller, or an
  entry that failed on the task: every pose of it);
- a run **succeeds** when it finished ok with a steady-state position error below the task's
  tolerance (the batch engine's ``success``);
- a metric's value, for an entry on a task or over the whole tier, is the **median over the
  finished runs** (the settling time: over those that settled); ``-`` when there is none;
- the **rank** of an entry on a task orders the entries by their number of successes (more is
  better), then by the median RMS position error (lower is better; none is worst); entries equal
  on both share the mean of their places. The **mean rank** is the mean over the tasks, and
  orders the leaderboard (then the entry's name).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from etsmc.metrics import metric
from etsmc.montecarlo import FINISHED, STATUS_DEGRADED
from etsmc.result import write_text_atomic

METRIC_COLUMNS = ("rms_position_error", "position_error", "settling_time", "energy_applied",
                  "peak_v", "peak_omega", "time_saturated", "transmissions_per_minute")
"""The registry's metrics the leaderboard shows, in order (names of
:data:`etsmc.metrics.METRICS`)."""
COUNT_COLUMNS = ("runs", "success", "degraded", "diverged")
RANK_BY = "rms_position_error"
"""The metric that orders entries with as many successes on a task."""


def _column(record: dict, name: str) -> np.ndarray:
    if not record["rows"]:
        return np.zeros(0)
    i = record["columns"].index(name)
    return np.array([np.nan if r[i] is None else float(r[i]) for r in record["rows"]])


def aggregate(records: list[dict]) -> dict:
    """Counts and medians (module docstring) over the runs of ``records``."""
    runs = sum(r["poses"] for r in records)
    ok = [r for r in records if r["error"] is None]
    status = np.concatenate([_column(r, "status") for r in ok]) if ok else np.zeros(0)
    success = np.concatenate([_column(r, "success") for r in ok]) if ok else np.zeros(0)
    finished = np.isin(status, FINISHED)
    row = {"runs": runs, "success": int(np.sum(success == 1)),
           "degraded": int(np.sum(status == STATUS_DEGRADED)),
           "diverged": runs - int(np.sum(finished))}
    for key in METRIC_COLUMNS:
        values = (np.concatenate([_column(r, key) for r in ok])[finished] if ok else np.zeros(0))
        values = values[np.isfinite(values)]
        row[key] = float(np.median(values)) if values.size else math.nan
    return row


def ranks(rows: dict[str, dict]) -> dict[str, float]:
    """The rank of each entry on one task from its aggregated row (module docstring)."""
    keys = {name: (-row["success"], row[RANK_BY] if math.isfinite(row[RANK_BY]) else math.inf)
            for name, row in rows.items()}
    order = sorted(keys, key=lambda n: keys[n])
    out, i = {}, 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and keys[order[j + 1]] == keys[order[i]]:
            j += 1
        for n in order[i:j + 1]:
            out[n] = (i + j) / 2.0 + 1.0
        i = j + 1
    return out


class Leaderboard:
    """The tables of a benchmark from its result records (:func:`etsmc.bench.runner.run`)."""

    def __init__(self, records: list[dict], labels: dict[str, str], tag: str, tier: str,
                 event_triggered: frozenset[str] = frozenset()):
        self.tag, self.tier, self.labels = tag, tier, labels
        self.event_triggered = event_triggered
        """The entries that sample less often than every step (the transmissions figure)."""
        self.entries = list(dict.fromkeys(r["entry"] for r in records))
        self.tasks = list(dict.fromkeys(r["task"] for r in records))
        by = {(r["entry"], r["task"]): r for r in records}
        self.per_task = {t: {e: aggregate([by[e, t]]) for e in self.entries} for t in self.tasks}
        self.task_ranks = {t: ranks(self.per_task[t]) for t in self.tasks}
        self.errors = {(r["entry"], r["task"]): r["error"] for r in records if r["error"]}
        self.overall = {}
        for e in self.entries:
            row = aggregate([by[e, t] for t in self.tasks])
            row["mean_rank"] = float(np.mean([self.task_ranks[t][e] for t in self.tasks]))
            self.overall[e] = row
        self.order = sorted(self.entries, key=lambda e: (self.overall[e]["mean_rank"], e))

    # ------------------------------------------------------------------ text

    @staticmethod
    def header() -> list[str]:
        units = {k: metric(k).unit for k in METRIC_COLUMNS}
        return ["entry", "mean_rank", *COUNT_COLUMNS,
                *(f"{k} ({units[k]})" if units[k] else k for k in METRIC_COLUMNS)]

    def _cells(self, row: dict, rank: float) -> list[str]:
        def fmt(x: float) -> str:
            return "-" if not math.isfinite(x) else format(x, ".4g")
        return [fmt(rank), *(str(row[k]) for k in COUNT_COLUMNS),
                *(fmt(row[k]) for k in METRIC_COLUMNS)]

    def _table(self, rows: list[tuple[str, dict, float]]) -> list[str]:
        head = self.header()
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join([f"`{name}`", *self._cells(row, rank)]) + " |"
                  for name, row, rank in rows]
        return lines

    def summary_markdown(self) -> str:
        """The leaderboard table alone (what ``docs/bench.md`` shows)."""
        return "\n".join(self._table([(e, self.overall[e], self.overall[e]["mean_rank"])
                                      for e in self.order])) + "\n"

    def markdown(self) -> str:
        """``leaderboard.md``: the suite, the leaderboard, the entries, per-task tables."""
        runs = self.overall[self.order[0]]["runs"] if self.order else 0
        lines = [f"# Leaderboard: {self.tag}, tier {self.tier}", "",
                 f"{len(self.tasks)} tasks, {runs} runs per entry; medians over the finished "
                 "runs, rank by successes then RMS position error (docs/bench.md).", "",
                 self.summary_markdown(), "## Entries", ""]
        lines += [f"- `{e}`: {self.labels.get(e, '')}" for e in self.order]
        if self.errors:
            lines += ["", "## Failures", ""]
            lines += [f"- `{e}` on `{t}`: {msg}" for (e, t), msg in self.errors.items()]
        for t in self.tasks:
            lines += ["", f"## Task `{t}`", ""]
            lines += self._table([(e, self.per_task[t][e], self.task_ranks[t][e])
                                  for e in sorted(self.entries,
                                                  key=lambda e: (self.task_ranks[t][e], e))])
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        """``leaderboard.csv``: one row per (entry, task) and one per entry over every task
        (task ``all``), full precision."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["suite", "tier", "task", "entry", "rank", *COUNT_COLUMNS, *METRIC_COLUMNS])
        blank = lambda x: "" if not math.isfinite(x) else repr(x)
        for e in self.order:
            row = self.overall[e]
            w.writerow([self.tag, self.tier, "all", e, repr(row["mean_rank"]),
                        *(row[k] for k in COUNT_COLUMNS), *(blank(row[k]) for k in METRIC_COLUMNS)])
        for t in self.tasks:
            for e in self.order:
                row = self.per_task[t][e]
                w.writerow([self.tag, self.tier, t, e, repr(self.task_ranks[t][e]),
                            *(row[k] for k in COUNT_COLUMNS),
                            *(blank(row[k]) for k in METRIC_COLUMNS)])
        return buf.getvalue()

    def write(self, out: Path) -> list[Path]:
        """``leaderboard.md`` and ``leaderboard.csv`` (atomically) and the figures."""
        from etsmc.bench import figures

        written = [write_text_atomic(out / "leaderboard.md", self.markdown()),
                   write_text_atomic(out / "leaderboard.csv", self.csv())]
        written += figures.draw(self, out)
        return written


__all__ = ["COUNT_COLUMNS", "METRIC_COLUMNS", "RANK_BY", "Leaderboard", "aggregate", "ranks"]
