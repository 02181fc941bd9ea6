"""The benchmark's two figures, drawn with :mod:`etsmc.plots`' conventions (journal widths,
titles in the files' metadata, atomic saves in the chosen formats)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from etsmc import plots
from etsmc.metrics import axis_name


@plots.journal
def figure_ranks(board):
    """Heat map of each entry's rank on each task (1 is best), tasks down, entries across."""
    entries = board.order
    grid = np.array([[board.task_ranks[t][e] for e in entries] for t in board.tasks])
    height = 1.2 + 0.18 * len(board.tasks)
    fig, ax = plots.new_figure("double", (height, height))
    im = ax.imshow(grid, aspect="auto", cmap="viridis_r", vmin=1, vmax=max(len(entries), 2))
    ax.set_xticks(range(len(entries)), [plots.escape(e) for e in entries], rotation=45,
                  ha="right")
    ax.set_yticks(range(len(board.tasks)), [plots.escape(t) for t in board.tasks])
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            ax.text(j, i, format(grid[i, j], "g"), ha="center", va="center", fontsize=6,
                    color="white" if grid[i, j] < 0.5 * (1 + len(entries)) else "black")
    fig.colorbar(im, ax=ax, label="rank on the task (1: best)")
    plots.set_title(fig, f"{board.tag}, tier {board.tier}: rank of each entry on each task")
    return fig


@plots.journal
def figure_transmissions(board):
    """Median transmissions per minute against median RMS position error, one point per task
    and event-triggered entry (an entry's median over every task drawn larger)."""
    fig, ax = plots.new_figure("single", (2.8, 3.4))
    entries = [e for e in board.order if e in board.event_triggered]
    look = plots.styles(entries)
    for e in entries:
        style = {"color": look[e][1]["color"]}
        pts = [(board.per_task[t][e]["transmissions_per_minute"],
                board.per_task[t][e]["rms_position_error"]) for t in board.tasks]
        pts = [p for p in pts if all(math.isfinite(v) for v in p)]
        if pts:
            x, y = zip(*pts, strict=True)
            ax.scatter(x, y, s=8, alpha=0.5, **style)
        row = board.overall[e]
        if math.isfinite(row["transmissions_per_minute"]) and math.isfinite(
                row["rms_position_error"]):
            ax.scatter([row["transmissions_per_minute"]], [row["rms_position_error"]], s=40,
                       marker="D", edgecolor="black", label=look[e][0], **style)
    ax.set_xscale("log")
    ax.set_yscale("log")
    plots.legend(fig, *ax.get_legend_handles_labels())
    ax.set_xlabel(axis_name("transmissions_per_minute"))
    ax.set_ylabel("median steady-state RMS position error (m)")
    ax.grid(alpha=0.3)
    plots.set_title(fig, f"{board.tag}, tier {board.tier}: transmissions against accuracy")
    return fig


def draw(board, out: Path) -> list[Path]:
    """Draw and save both figures into ``out``; the transmissions figure only when an entry is
    event-triggered."""
    written = [plots.save(figure_ranks(board), out / "ranks.png")]
    if any(e in board.event_triggered for e in board.order):
        written.append(plots.save(figure_transmissions(board), out / "transmissions.png"))
    return written
