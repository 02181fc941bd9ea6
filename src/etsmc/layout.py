"""Where text and insets go in a figure: point labels that overlap nothing, insets in the empty
part of a panel, and mathtext written as plain text for file metadata and the output index.

- :func:`label_points` puts each label beside its point at the first free place of a few rings
  of growing distance, with a leader line beyond the nearest ring; free means inside the axes,
  clear of every other label, every marker, every drawn line and every leader line, and with a
  leader line that crosses no other label.
- :func:`inset_rect` chooses a corner of a panel where an inset and its tick labels cover no
  curve; when every corner is taken it raises the panel's upper limit so that the curves leave
  the upper band to the inset.
- :func:`plain` turns ``"Figure 1. $\\Psi(x)$ (2.5)"`` into ``"Figure 1. Ψ(x) (2.5)"``.

All geometry is matplotlib's own (window extents, :meth:`matplotlib.path.Path.intersects_bbox`).
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass

import numpy as np
from matplotlib.path import Path
from matplotlib.transforms import Bbox

# --------------------------------------------------------------------------- plain text

_SYMBOLS = {"pm": "±", "mp": "∓", "geq": "≥", "ge": "≥", "leq": "≤", "le": "≤", "neq": "≠",
            "times": "\u00d7", "cdot": "·", "infty": "∞", "sqrt": "√", "int": "∫", "sum": "∑",
            "partial": "∂", "approx": "≈", "to": "→", "rightarrow": "→", "ell": "\u2113",
            ",": " ", ";": " ", "!": "", " ": " ", "quad": " ", "%": "%", "$": "$", "_": "_"}
"""Mathtext commands that are a symbol (the Greek letters are found by their Unicode name)."""
_ACCENTS = {"hat": "\u0302", "bar": "\u0304", "tilde": "\u0303", "dot": "\u0307",
            "check": "\u030c", "vec": "\u20d7"}
"""Accents, written as the combining character after their letter."""
_STYLES = ("mathrm", "mathit", "mathbf", "mathsf", "mathtt", "mathcal", "text", "operatorname")
"""Font commands: their argument is kept as it is."""


def _command(name: str) -> str:
    if name in _SYMBOLS:
        return _SYMBOLS[name]
    case = "CAPITAL" if name[:1].isupper() else "SMALL"
    try:
        return unicodedata.lookup(f"GREEK {case} LETTER {name.upper()}")
    except KeyError:
        return name  # \max, \log, \sin: the operator's name


def _group(text: str, i: int) -> tuple[str, int]:
    """The argument starting at ``text[i]`` (a ``{...}`` group or one character) and the index
    after it."""
    if i < len(text) and text[i] == "{":
        depth, j = 1, i + 1
        while j < len(text) and depth:
            depth += {"{": 1, "}": -1}.get(text[j], 0)
            j += 1
        return text[i + 1:j - 1], j
    if i < len(text) and text[i] == "\\":
        m = re.match(r"\\([A-Za-z]+|.)", text[i:])
        return (m.group(0), i + len(m.group(0))) if m else ("", i + 1)
    return text[i:i + 1], i + 1


def _math(text: str) -> str:
    """One mathtext expression (between dollars) as plain text."""
    out, i = [], 0
    while i < len(text):
        c = text[i]
        if c == "\\":
            m = re.match(r"\\([A-Za-z]+|.)", text[i:])
            name = m.group(1)
            i += len(m.group(0))
            if name in _ACCENTS:
                arg, i = _group(text, i)
                out.append(_math(arg) + _ACCENTS[name])
            elif name in _STYLES:
                arg, i = _group(text, i)
                out.append(_math(arg))
            elif name == "frac":
                num, i = _group(text, i)
                den, i = _group(text, i)
                out.append(f"({_math(num)})/({_math(den)})")
            elif name == "sqrt":
                arg, i = _group(text, i)
                inner = _math(arg)
                out.append("√" + (inner if len(inner) == 1 else f"({inner})"))
            else:
                out.append(_command(name))
        elif c in "_^":
            arg, i = _group(text, i + 1)
            inner = _math(arg)
            out.append(c + (inner if len(inner) <= 1 else f"({inner})"))
        elif c in "{}":
            i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def plain(text: str) -> str:
    """``text`` with each mathtext part (``$...$``) written in plain Unicode, ``\\$`` (a dollar
    drawn literally) as ``$`` and line breaks as ``"; "``: a title as a file's metadata and the
    output index show it."""
    parts = re.split(r"(?<!\\)\$", str(text))
    if len(parts) % 2 == 0:  # an odd number of dollars: the last one is no mathtext
        parts[-2:] = ["$".join(parts[-2:])]
    out = [_math(p) if k % 2 else p for k, p in enumerate(parts)]
    return re.sub(r"\s*\n\s*", "; ", "".join(out).replace(r"\$", "$")).strip()


# --------------------------------------------------------------------------- point labels

RINGS_PT = (2.0, 10.0, 20.0, 34.0)
"""Gap between a label and its point on each ring tried (points); beyond the first a leader line
joins them."""
ANGLES = (45.0, 135.0, 315.0, 225.0, 0.0, 180.0, 90.0, 270.0)
"""Directions tried on each ring (degrees, in this order)."""


@dataclass(frozen=True)
class PointLabel:
    """A label to put beside a point (data coordinates)."""

    x: float
    y: float
    text: str
    color: str = "k"


def _obstacles(ax) -> tuple[list[Path], list[Bbox]]:
    """Every drawn line of ``ax`` as a path and every marker as a box, in display
    coordinates."""
    paths, boxes = [], []
    for line in ax.get_lines():
        if not line.get_visible():
            continue
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy) == 0:
            continue
        if line.get_linestyle() not in ("None", "none", " ", "") and len(xy) > 1:
            paths.append(Path(xy))
        if line.get_marker() not in (None, "None", "none", " ", ""):
            r = 0.5 * line.get_markersize() * ax.figure.dpi / 72.0 + 1.0
            boxes += [Bbox.from_extents(px - r, py - r, px + r, py + r) for px, py in xy]
    return paths, boxes


def _free(box: Bbox, frame: Bbox, taken: list[Bbox], paths: list[Path]) -> bool:
    """Whether ``box`` lies inside ``frame``, overlaps none of ``taken`` and crosses none of
    ``paths``."""
    if not (frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0
            and box.y1 <= frame.y1):
        return False
    if any(box.overlaps(other) for other in taken):
        return False
    return not any(p.intersects_bbox(box, filled=False) for p in paths)


def label_points(ax, labels: list[PointLabel], fontsize: float = 7.0) -> list:
    """Annotate ``ax`` with each of ``labels`` where it overlaps nothing (module docstring);
    return the annotations made (a label with no free place within the axes is left out).

    The figure's layout is computed first (:meth:`~matplotlib.figure.Figure.draw_without_rendering`),
    so the places hold in the saved file; the labels are kept out of the layout, so drawing them
    does not move the axes."""
    fig = ax.figure
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    paths, markers = _obstacles(ax)
    scale = fig.dpi / 72.0
    taken: list[Bbox] = list(markers)
    made = []
    for lab in labels:
        px, py = ax.transData.transform((lab.x, lab.y))
        if not (np.isfinite(px) and np.isfinite(py)):
            continue
        probe = ax.text(0, 0, lab.text, fontsize=fontsize)
        ext = probe.get_window_extent(renderer)
        probe.remove()
        w, h = ext.width + 2.0, ext.height + 2.0
        spot = None
        for ring, gap in enumerate(RINGS_PT):
            for angle in ANGLES:
                a = np.deg2rad(angle)
                # the centre on an ellipse around the point, so that the gap is the same on
                # every side of a wide label
                cx = px + np.cos(a) * (w / 2 + gap * scale)
                cy = py + np.sin(a) * (h / 2 + gap * scale)
                box = Bbox.from_bounds(cx - w / 2, cy - h / 2, w, h)
                leader = Path([(px, py), (cx, cy)]) if ring > 0 else None
                if _free(box, frame, taken, paths) and (
                        leader is None or not any(leader.intersects_bbox(b, filled=False)
                                                  for b in taken[len(markers):])):
                    spot = (ring, cx - px, cy - py, box, leader)
                    break
            if spot:
                break
        if spot is None:
            continue
        ring, dx, dy, box, leader = spot
        taken.append(box)
        if leader is not None:  # later labels keep clear of this one's leader line
            paths.append(leader)
        arrow = ({"arrowstyle": "-", "color": lab.color, "lw": 0.5, "shrinkA": 0.0,
                  "shrinkB": 1.5} if ring > 0 else None)
        note = ax.annotate(lab.text, (lab.x, lab.y), xytext=(dx / scale, dy / scale),
                           textcoords="offset points", ha="center", va="center",
                           fontsize=fontsize, color=lab.color, arrowprops=arrow, zorder=40,
                           annotation_clip=False)
        note.set_in_layout(False)
        made.append(note)
    return made


# --------------------------------------------------------------------------- insets

INSET = (0.36, 0.40)
"""Width and height of an inset, as a fraction of its panel."""
LABEL_ROOM = (0.38, 0.17)
"""Room kept free left of and below an inset for its tick labels (in, at 7 pt)."""
EDGE = 0.02
"""Gap between an inset and its panel's edge, as a fraction of the panel."""
CORNERS = ("upper right", "lower right", "upper left", "lower left")
"""Corners tried for an inset, in this order."""


def _room(ax) -> tuple[float, float]:
    """:data:`LABEL_ROOM` as a fraction of the panel (from its size before the layout, a little
    smaller than after it: the room is never too small)."""
    pos = ax.get_position()
    fig_w, fig_h = ax.figure.get_size_inches()
    return (LABEL_ROOM[0] / max(pos.width * fig_w, 1e-3),
            LABEL_ROOM[1] / max(pos.height * fig_h, 1e-3))


def _corner_rect(corner: str, room: tuple[float, float]) -> tuple[float, float, float, float]:
    w, h = INSET
    x0 = 1.0 - EDGE - w if corner.endswith("right") else room[0] + EDGE
    y0 = 1.0 - EDGE - h if corner.startswith("upper") else room[1] + EDGE
    return x0, y0, w, h


def _covered(rect: tuple[float, float, float, float], room: tuple[float, float],
             curves: list[np.ndarray]) -> bool:
    """Whether a curve (``(n, 2)`` in axes coordinates) crosses ``rect`` or the room of its
    tick labels."""
    x0, y0, w, h = rect
    box = Bbox.from_extents(x0 - room[0], y0 - room[1], x0 + w, y0 + h)
    return any(len(c) > 0 and Path(c).intersects_bbox(box, filled=False) for c in curves)


def inset_rect(ax, curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[float, ...]:
    """``(x0, y0, width, height)`` in axes coordinates of an inset of ``ax`` that covers none of
    ``curves`` (each ``(x, y)`` in data coordinates, as drawn): the first corner of
    :data:`CORNERS` left free by the curves, else the upper right one after raising the panel's
    upper limit so that every curve stays below the inset and its tick labels."""
    ax.get_xlim(), ax.get_ylim()  # the limits autoscaling gives the curves drawn so far
    to_axes = ax.transData + ax.transAxes.inverted()
    drawn = []
    for x, y in curves:
        xy = to_axes.transform(np.column_stack([x, y]).astype(float))
        drawn.append(xy[np.all(np.isfinite(xy), axis=1)])
    room = _room(ax)
    for corner in CORNERS:
        rect = _corner_rect(corner, room)
        if not _covered(rect, room, drawn):
            return rect
    rect = _corner_rect("upper right", room)
    lo, hi = ax.get_ylim()
    keep = rect[1] - room[1] - EDGE  # the share of the panel the curves keep, at the bottom
    ax.set_ylim(lo, lo + (hi - lo) / keep)
    return rect


__all__ = ["PointLabel", "inset_rect", "label_points", "plain"]
