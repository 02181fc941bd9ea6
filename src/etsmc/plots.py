"""Figures as pure functions of results (matplotlib, Agg backend), numbered as in the article.

Every function takes ``{label: Result}`` so that the same figure holds one controller or several.
A label that names a scheme of :data:`SCHEMES` (its key, such as ``"proposed_et"``, or its name)
is drawn under that scheme's name, colour and line style in every figure; any other label is
drawn literally in a colour no scheme uses.

Style (every figure), for a journal's page:

- drawn at a journal's column width, :data:`SINGLE_COLUMN` (3.5 in) or :data:`DOUBLE_COLUMN`
  (7 in), with matplotlib's constrained layout: the saved file has exactly the size drawn (no
  tight bounding box); each figure has its own width (``width="auto"``) unless
  :func:`output_options` asks every figure for one (``"single"``, ``"double"``);
- text of 7-8 pt at that size (:data:`RC`), TrueType fonts in PDF files (Type 42, not Type 3)
  and text kept as text in SVG files;
- no title drawn: a figure's title goes into each file's metadata (in plain text,
  :func:`etsmc.layout.plain`), and is drawn only with ``output_options(titles=True)``
  (``--titles``); legends sit above the panels, outside the data;
- axis labels are mathematics (mathtext) with their units: ``$E_\\theta$ (rad)``,
  ``$t_{k+1} - t_k$ (s)``, ``$d_1 - \\hat{d}_1$ (m/s)``;
- the posture error figure has, beside each error, a logarithmic ``|E|`` panel, so that the
  steady-state error (about 1e-4 m in Experiment 1) is visible next to the 1 m transient;
- the proposed scheme (:attr:`Scheme.lead`) is drawn on top of every other curve, at full
  width; the others are drawn smoothest on top, and a chattering curve (far larger total
  variation than the smoothest one) underneath, thinner and translucent, so it hides nothing;
- files are written in every format of :data:`FORMATS` asked for (``png``, ``pdf``, ``svg``) at
  the chosen dpi (:func:`save`, :func:`save_all`, or :func:`output_options` around code that
  saves figures).

Every figure draws any run: of any length, diverged or not, with any name.

- Zoom insets cover a window placed by the run's length ``T`` (:func:`zoom_window`):
  ``[2T/3, 2T/3 + min(T/12, 5 s)]`` for the sliding variable and the estimation error,
  ``[2T/3, 2T/3 + min(T/30, 2 s)]`` for the command (for the article's 60 s runs: 40-45 s and
  40-42 s); a run too short to hold ``MIN_INSET_SAMPLES`` samples in its window gets no inset.
  An inset sits in a corner that no curve crosses, or above the curves
  (:func:`etsmc.layout.inset_rect`): it covers no data.
- Titles and run names are escaped (:func:`escape`): a ``$`` is drawn as a dollar sign, never as
  mathtext, a label starting with ``_`` is still shown, non-printable characters become ``?``
  and long texts are shortened.
- Drawn values are made finite (:func:`drawable`): ``NaN`` and infinite samples are left out
  (a gap in the curve), finite values beyond ``+-CLIP`` are drawn at ``+-CLIP``; the axes say
  so. Curves longer than ``MAX_POINTS`` samples are decimated for drawing only, keeping the
  minimum and the maximum of every bucket of consecutive samples (:func:`decimate`), so peaks
  and chattering envelopes are drawn as they are.
- A figure that cannot be drawn (no result, a run with no sample, no finite value at all)
  raises ``ValueError`` with the reason; :func:`save_all` turns that into a skipped figure.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from etsmc.functions import pi_, psi, psi_coefficients
from etsmc.layout import PointLabel, inset_rect, label_points, plain
from etsmc.result import Result, atomic_path

STYLE = {"linewidth": 1.0}
CLIP = 1e30
"""Finite values beyond ``+-CLIP`` are drawn at ``+-CLIP``."""
LOG_FLOOR = 1e-12
"""Smallest ``|E|`` drawn on the logarithmic panels (an exact zero is drawn there)."""
MAX_POINTS = 8000
"""Longest curve drawn as is; longer ones are decimated (min and max per bucket)."""
MIN_INSET_SAMPLES = 10
"""Fewest samples in the zoom window for an inset to be drawn."""
TEXT_CHARS = 160
"""Longest title or label drawn; longer ones are shortened."""
SINGLE_COLUMN = 3.5
"""Width of a single-column figure (in)."""
DOUBLE_COLUMN = 7.0
"""Width of a double-column figure (in)."""
WIDTHS = {"single": SINGLE_COLUMN, "double": DOUBLE_COLUMN}
"""The journal widths (in) a figure is drawn at."""
WIDTH_CHOICES = ("auto", *WIDTHS)
"""``auto``: each figure at its own width; ``single``, ``double``: every figure at that one."""
MAX_INCHES = 40.0
"""Largest side of a figure :func:`save` writes (no figure of this module comes near it: their
sizes are fixed, the widest is :data:`DOUBLE_COLUMN`)."""
FORMATS = ("png", "pdf", "svg")
"""File formats :func:`save` writes."""
DEFAULT_DPI = 150
"""Resolution of PNG files unless told otherwise (vector formats ignore it except for images)."""
CHATTER_RATIO = 5.0
"""A curve whose total variation exceeds this many times the smoothest one's is chattering."""
RC = {
    # TrueType in PDF and PostScript (Type 3 fonts are refused by journals' checks), text as
    # text in SVG (editable, searchable)
    "pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none",
    "font.size": 8.0, "axes.labelsize": 8.0, "axes.titlesize": 8.0, "figure.titlesize": 9.0,
    "xtick.labelsize": 7.0, "ytick.labelsize": 7.0, "legend.fontsize": 7.0,
    "axes.linewidth": 0.6, "grid.linewidth": 0.4, "xtick.major.width": 0.6,
    "ytick.major.width": 0.6, "xtick.major.size": 2.5, "ytick.major.size": 2.5,
    "xtick.minor.size": 1.5, "ytick.minor.size": 1.5, "lines.markersize": 4.0,
    "legend.handlelength": 1.8, "legend.columnspacing": 1.2, "legend.borderaxespad": 0.2,
    "figure.constrained_layout.h_pad": 0.02, "figure.constrained_layout.w_pad": 0.02,
    "savefig.pad_inches": 0.0,
}
"""matplotlib settings every figure of this module is drawn and saved with (at the sizes of
:data:`WIDTHS`: 7-8 pt text)."""
NOTE_SIZE = 7.0
"""Size of the notes a figure writes beside its data (non-finite samples, runs not drawn)."""
INSET_TEXT = 7.0
"""Size of an inset's tick labels (pt): the size of the panels' own."""

_OPTIONS: dict = {"formats": ("png",), "dpi": DEFAULT_DPI, "titles": False, "width": "auto"}


@dataclass(frozen=True)
class Scheme:
    """How one scheme is named and drawn in every figure."""

    name: str
    """Legend name (may hold mathtext)."""
    color: str
    linestyle: str = "-"
    marker: str = "o"
    lead: bool = False
    """The article's proposed scheme: drawn on top of the others and never faint."""


SCHEMES: dict[str, Scheme] = {
    # Okabe-Ito colours: distinguishable with every common colour-vision deficiency
    "proposed": Scheme("Proposed (3.29) + observer (3.22)", "#0072B2", "-", "o", lead=True),
    "fsmc_do1": Scheme("FSMC (4.1)-(4.4) + Do1", "#D55E00", "-", "s"),
    "fc_do2": Scheme("FC (4.5)-(4.6) + Do2", "#009E73", "--", "^"),
    "proposed_et": Scheme("Proposed ET (3.42)-(3.44)", "#0072B2", "-", "o", lead=True),
    "nath_et": Scheme("Nath et al. ET (reconstructed)", "#E69F00", "-", "^"),
    "periodic": Scheme("Periodic sampling, controller (3.42)", "#CC79A7", "--", "s"),
    "continuous": Scheme("Continuous (every step)", "#000000", ":", "D"),
}
"""Every scheme of the article, keyed as the experiments key them."""
ALIASES = {"proposed controller": "proposed", "fsmc+do1": "fsmc_do1", "fc+do2": "fc_do2",
           "fsmc": "fsmc_do1", "fc": "fc_do2", "nath": "nath_et",
           "proposed et (3.42)-(3.44)": "proposed_et", "nath et al. (reconstruction)": "nath_et"}
"""Other spellings of a scheme (older labels, controller kinds) mapped to its key."""
OTHER_COLORS = ("#56B4E9", "#F0E442", "#882255", "#44AA99", "#999933", "#AA4499", "#332288")
"""Colours of runs that are not one of :data:`SCHEMES`, in turn."""
REFERENCE_STYLE = {"color": "0.35", "linestyle": "--", "linewidth": 0.9}


def scheme_of(label: object) -> Scheme | None:
    """The :class:`Scheme` a run label names (its key, its name or an alias), else ``None``."""
    key = str(label).strip()
    if key in SCHEMES:
        return SCHEMES[key]
    low = key.lower()
    for s in SCHEMES.values():
        if s.name.lower() == low:
            return s
    return SCHEMES.get(ALIASES.get(low, ""))


def styles(labels: Iterable[object]) -> dict:
    """``{label: (legend text, line keywords)}``: a scheme's name, colour and line style, or for
    any other label its escaped text and the next colour of :data:`OTHER_COLORS`."""
    out, other = {}, 0
    for label in labels:
        s = scheme_of(label)
        if s is not None:
            out[label] = (s.name, {"color": s.color, "linestyle": s.linestyle})
        else:
            out[label] = (_label(label), {"color": OTHER_COLORS[other % len(OTHER_COLORS)]})
            other += 1
    return out


def _leads(labels: Iterable[object]) -> list:
    """The labels that name a lead scheme (:attr:`Scheme.lead`)."""
    return [k for k in labels if (s := scheme_of(k)) is not None and s.lead]


def parse_formats(text: str | Iterable[str]) -> tuple[str, ...]:
    """``"png,pdf"`` (or a sequence) as a tuple of formats of :data:`FORMATS`; ``ValueError``
    naming the bad value and the allowed ones."""
    items = text.split(",") if isinstance(text, str) else list(text)
    out = tuple(dict.fromkeys(i.strip().lower().lstrip(".") for i in items if i.strip()))
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ValueError(f"format {bad[0] if bad else text!r} not supported; allowed: "
                         f"{', '.join(FORMATS)} (comma-separated)")
    return out


def check_dpi(dpi: float) -> float:
    """``dpi`` if it is a resolution matplotlib can write (10 to 2400), else ``ValueError``."""
    if not (isinstance(dpi, (int, float)) and np.isfinite(dpi) and 10 <= dpi <= 2400):
        raise ValueError(f"dpi {dpi!r} out of range; allowed: 10 to 2400")
    return float(dpi)


def check_width(width: str) -> str:
    """``width`` if it is one of :data:`WIDTH_CHOICES`, else ``ValueError`` naming them."""
    if width not in WIDTH_CHOICES:
        raise ValueError(f"width {width!r} not supported; allowed: {', '.join(WIDTH_CHOICES)} "
                         f"(single: {SINGLE_COLUMN:g} in, double: {DOUBLE_COLUMN:g} in)")
    return width


@contextlib.contextmanager
def output_options(formats: str | Iterable[str] | None = None, dpi: float | None = None,
                   titles: bool | None = None, width: str | None = None) -> Iterator[None]:
    """Within the block, figures are drawn and saved with these options unless told otherwise
    (so that the experiments' figures follow the command line's ``--format``, ``--dpi``,
    ``--titles`` and ``--width``): :func:`save` writes ``formats`` at ``dpi``; ``titles`` draws
    each figure's title; ``width`` (:data:`WIDTH_CHOICES`) sets every figure's width."""
    before = dict(_OPTIONS)
    if formats is not None:
        _OPTIONS["formats"] = parse_formats(formats)
    if dpi is not None:
        _OPTIONS["dpi"] = check_dpi(dpi)
    if titles is not None:
        _OPTIONS["titles"] = bool(titles)
    if width is not None:
        _OPTIONS["width"] = check_width(width)
    try:
        yield
    finally:
        _OPTIONS.clear()
        _OPTIONS.update(before)


def current_formats() -> tuple[str, ...]:
    """The formats :func:`save` writes by default now."""
    return tuple(_OPTIONS["formats"])


def journal(fn: Callable) -> Callable:
    """Draw the figure ``fn`` returns with :data:`RC` (text sizes are fixed when text is
    made): the decorator of every figure function."""
    @functools.wraps(fn)
    def drawn(*args, **kwargs):
        with plt.rc_context(RC):
            return fn(*args, **kwargs)
    return drawn


def new_figure(width: str, heights: tuple[float, float], nrows: int = 1, ncols: int = 1,
               **kwargs):
    """``plt.subplots`` at a journal width with constrained layout: ``width`` is the figure's
    own (``"single"`` or ``"double"``) unless :func:`output_options` sets one; ``heights`` are
    its heights (in) at the single and the double width."""
    chosen = _OPTIONS["width"] if _OPTIONS["width"] != "auto" else width
    size = (WIDTHS[chosen], heights[0] if chosen == "single" else heights[1])
    return plt.subplots(nrows, ncols, figsize=size, layout="constrained", **kwargs)


def panel_row(n: int, heights: tuple[float, float], **kwargs):
    """``n`` panels side by side at the double width, or one above the other when every
    figure is drawn at the single width (:func:`output_options`); ``heights`` as for
    :func:`new_figure`. Returns ``(fig, axes)``, ``axes`` a flat array."""
    if _OPTIONS["width"] == "single":
        fig, axes = new_figure("single", heights, n, 1, squeeze=False, **kwargs)
    else:
        fig, axes = new_figure("double", heights, 1, n, squeeze=False, **kwargs)
    return fig, axes.ravel()


def is_single(fig) -> bool:
    """Whether ``fig`` is drawn at the single-column width."""
    return bool(fig.get_figwidth() < 0.5 * (SINGLE_COLUMN + DOUBLE_COLUMN))


def set_title(fig, text: str) -> None:
    """``text`` is ``fig``'s title: kept for the files' metadata (:func:`save`) and drawn
    above the figure only with ``output_options(titles=True)``. ``text`` is drawn as given
    (mathtext allowed): escape a run's name with :func:`escape`."""
    fig.set_label(text)
    if _OPTIONS["titles"]:
        fig.suptitle(text)


def escape(text: object) -> str:
    """``text`` as matplotlib draws it literally: ``$`` escaped (no mathtext), non-printable
    characters replaced by ``?``, at most :data:`TEXT_CHARS` characters."""
    text = "".join(c if c.isprintable() else "?" for c in str(text))
    if len(text) > TEXT_CHARS:
        text = text[:TEXT_CHARS - 3] + "..."
    return text.replace("$", r"\$")


def _label(text: object) -> str:
    """A legend label: escaped, and not hidden by matplotlib's leading-underscore rule."""
    text = escape(text)
    return " " + text if text.startswith("_") else text


def drawable(y: np.ndarray) -> tuple[np.ndarray, int, int]:
    """``(y_drawn, n_nonfinite, n_clipped)``: non-finite samples set to ``nan`` (not drawn),
    finite ones clipped to ``+-CLIP``."""
    y = np.array(y, dtype=np.float64)
    bad = ~np.isfinite(y)
    y[bad] = np.nan
    big = np.abs(y) > CLIP
    np.clip(y, -CLIP, CLIP, out=y)
    return y, int(np.count_nonzero(bad)), int(np.count_nonzero(big))


def decimate(*columns: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of the samples to draw: all of them if there are at most ``max_points``;
    otherwise, over ``max_points // 2`` buckets of consecutive samples, the first and last
    sample, and per bucket and column the minimum, the maximum and the first ``nan`` (so that
    peaks and gaps survive)."""
    n = len(columns[0])
    if n <= max_points:
        return np.arange(n)
    buckets = max(max_points // 2, 1)
    size = -(-n // buckets)
    pad = buckets * size - n
    base = np.arange(buckets) * size
    picks = [np.array([0, n - 1])]
    for col in columns:
        y = np.concatenate([np.asarray(col, dtype=np.float64), np.full(pad, np.nan)])
        y = y.reshape(buckets, size)
        nan = np.isnan(y)
        picks.append(base + np.argmin(np.where(nan, np.inf, y), axis=1))
        picks.append(base + np.argmax(np.where(nan, -np.inf, y), axis=1))
        has_nan = nan.any(axis=1)
        picks.append((base + np.argmax(nan, axis=1))[has_nan])
    idx = np.unique(np.concatenate(picks))
    return idx[idx < n]


def _results(results) -> dict:
    if isinstance(results, Result):
        results = {"run": results}
    if not results:
        raise ValueError("no result to draw")
    for label, res in results.items():
        if len(res.t) == 0:
            raise ValueError(f"run {label!r} logged no sample")
    return results


def _note(ax, nonfinite: int, clipped: int) -> None:
    """Say above the panel (outside the data) how many samples are not drawn as they are."""
    parts = []
    if nonfinite:
        parts.append(f"{nonfinite} non-finite samples not drawn")
    if clipped:
        parts.append(f"{clipped} samples beyond +-{CLIP:.0e} drawn at the limit")
    if parts:
        ax.text(1.0, 1.02, "; ".join(parts), transform=ax.transAxes, ha="right", va="bottom",
                fontsize=NOTE_SIZE - 0.5, color="0.3")


def _end_time(results: dict) -> float:
    return max(float(res.t[-1]) for res in results.values())


def zoom_window(t_end: float, fraction: float, longest: float,
                t_start: float = 0.0) -> tuple[float, float]:
    """Zoom window ``[t0 + 2L/3, t0 + 2L/3 + min(fraction L, longest)]`` of a run of length
    ``L = t_end - t_start``: inside the steady state, placed by the run's own length."""
    length = t_end - t_start
    lo = t_start + 2.0 * length / 3.0
    return lo, lo + min(fraction * length, longest)


def figure_title(fig) -> str:
    """The title of a figure (the one :func:`set_title` gave it, else its suptitle, else its
    first axes' title), with escaped dollars unescaped."""
    text = fig.get_label() or fig.get_suptitle() or (fig.axes[0].get_title() if fig.axes else "")
    return text.replace(r"\$", "$")


def save(fig, path: str | Path, formats: str | Iterable[str] | None = None,
         dpi: float | None = None) -> Path:
    """Save ``fig`` atomically in each of ``formats`` and close it; return the first file.

    ``path``'s suffix is replaced by each format's (``figure06.png`` -> ``figure06.pdf``, ...);
    ``formats`` and ``dpi`` default to those of :func:`output_options` (PNG at
    :data:`DEFAULT_DPI`). The file has the figure's own size (no tight bounding box: a figure
    without a layout engine gets the constrained one) and :data:`RC`'s fonts (TrueType in
    PDF). The figure's title (:func:`figure_title`) goes into each file's metadata in plain text
    (:func:`etsmc.layout.plain`); a suptitle is drawn only with ``output_options(titles=True)``.
    A character the font lacks (in a run's name) is drawn as a box, without a warning.
    """
    path = Path(path)
    formats = parse_formats(formats) if formats is not None else current_formats()
    dpi = check_dpi(dpi) if dpi is not None else _OPTIONS["dpi"]
    written = []
    try:
        with warnings.catch_warnings(), plt.rc_context(RC):
            warnings.filterwarnings("ignore", message="Glyph .* missing from font")
            # an artist placed far outside the axes cannot be laid out: drawn where it is
            warnings.filterwarnings("ignore", message="constrained_layout not applied")
            if fig.get_layout_engine() is None:
                fig.set_layout_engine("constrained")
            title = plain(figure_title(fig))
            if fig.get_suptitle() and not _OPTIONS["titles"]:
                fig.suptitle("").set_in_layout(False)
            for fmt in formats:
                target = path.with_suffix(f".{fmt}")
                meta = {"Title": title} if title else {}
                if fmt == "svg":
                    meta["Date"] = None  # the same figure gives the same file
                with atomic_path(target) as tmp:
                    fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta)
                written.append(target)
    finally:
        plt.close(fig)
    return written[0]


def _finish_axes(ax, xlabel: str | None = None, ylabel: str | None = None) -> None:
    if xlabel:
        ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def legend(fig, handles: list, labels: list[str], ncol: int | None = None) -> None:
    """One legend above the panels, outside the data (constrained layout makes room), in as
    many columns as fit the figure's width."""
    if not handles:
        return
    if ncol is None:
        ncol = _columns(labels, fig.get_figwidth())
    fig.legend(handles, labels, loc="outside upper center", ncol=ncol, frameon=False)


def _columns(labels: list[str], width: float) -> int:
    """Most legend columns whose entries fit ``width`` (in): each column as wide as its widest
    text (measured as matplotlib draws it, mathtext included) plus the handle and spacing."""
    from matplotlib.textpath import TextPath

    size = RC["legend.fontsize"]
    extra = (RC["legend.handlelength"] + 0.8 + RC["legend.columnspacing"]) * size  # pt
    texts = []
    for t in labels:
        try:
            texts.append(TextPath((0, 0), t, size=size).get_extents().width + extra)
        except ValueError:  # text mathtext cannot parse: drawn literally, about 0.55 em a letter
            texts.append(0.55 * size * len(t) + extra)
    for ncol in range(len(texts), 1, -1):
        rows = -(-len(texts) // ncol)
        cols = [max(texts[i:i + rows]) for i in range(0, len(texts), rows)]
        if sum(cols) <= 72.0 * (width - 0.15):
            return ncol
    return 1


def figure_legend(fig):
    """The legend of a figure of this module (above its panels), or ``None``."""
    return fig.legends[0] if fig.legends else None


@journal
def figure_psi(xi: float = 0.5, alpha3: float = 1.0, derivative: bool = False):
    """Figure 1 (``Psi``, (2.5)) or Figure 2 (its derivative ``Pi``, (3.5)), Remark 1's
    ``xi = 0.5, alpha_3 = 1``; single column."""
    c = psi_coefficients(xi, alpha3)
    x = np.linspace(-3.0, 3.0, 2001)
    fn = pi_ if derivative else psi
    y = np.array([fn(v, c) for v in x])
    fig, ax = new_figure("single", (2.5, 3.2))
    name = r"$\Pi(x) = \mathrm{d}\Psi/\mathrm{d}x$" if derivative else r"$\Psi(x)$"
    curve, = ax.plot(x, y, color=SCHEMES["proposed"].color, **STYLE)
    for b in (-1.0, -xi, xi, 1.0):
        mark = ax.axvline(b, color="0.6", linewidth=0.7, linestyle="--")
    _finish_axes(ax, "$x$ (dimensionless)", name)
    legend(fig, [curve, mark], [rf"{name}, $\xi = {xi:g}$, $\alpha_3 = {alpha3:g}$",
                                 r"$x = \pm\xi$, $\pm 1$"])
    set_title(fig, (r"Figure 2. Derivative $\Pi$ of $\Psi$ (3.5)" if derivative
                    else r"Figure 1. Transition function $\Psi(x)$ (2.5)")
              + rf", $\xi = {xi:g}$, $\alpha_3 = {alpha3:g}$")
    return fig


@journal
def figure_position(results: dict, title: str):
    """Robot path and reference in the plane (Figures 4, 5, 14); start and end marked; the
    proposed scheme drawn last, on top. Single column."""
    results = _results(results)
    look = styles(results)
    fig, ax = new_figure("single", (3.7, 5.2))
    first = next(iter(results.values()))
    drawn = 0
    bad = clipped = 0
    leads = _leads(results)
    order = [k for k in results if k not in leads] + leads
    curves = [(None, first.q_ref), *((k, results[k].q) for k in order)]
    handles, names = [], []
    for z, (label, q) in enumerate(curves):
        x, bx, cx = drawable(q[:, 0])
        y, by, cy = drawable(q[:, 1])
        bad, clipped = bad + bx + by, clipped + cx + cy
        idx = decimate(x, y)
        drawn += int(np.count_nonzero(np.isfinite(x) & np.isfinite(y)))
        if label is None:
            handles += ax.plot(x[idx], y[idx], zorder=2, **REFERENCE_STYLE)
            names.append("reference")
            continue
        name, kw = look[label]
        handles += ax.plot(x[idx], y[idx], zorder=3 + z, **{**STYLE, **kw})
        names.append(name)
        ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
        if ok.size:
            ax.plot(x[ok[0]], y[ok[0]], "o", ms=4, color=kw["color"], mec="k", mew=0.4,
                    zorder=20 + z)
            ax.plot(x[ok[-1]], y[ok[-1]], "s", ms=4, color=kw["color"], mec="k", mew=0.4,
                    zorder=20 + z)
    if drawn == 0:
        plt.close(fig)
        raise ValueError("no finite position to draw")
    _finish_axes(ax, "$x$ (m)", "$y$ (m)")
    ax.set_aspect("equal", adjustable="datalim")
    handles += [Line2D([], [], ls="", marker="o", ms=4, color="0.5", mec="k", mew=0.4),
                Line2D([], [], ls="", marker="s", ms=4, color="0.5", mec="k", mew=0.4)]
    names += ["start", "end"]
    legend(fig, handles, names)
    set_title(fig, escape(title))
    _note(ax, bad, clipped)
    return fig


def _series(results: dict, key: str, i: int, transform) -> dict:
    """``{label: (t, y_drawn, n_nonfinite, n_clipped)}`` of column ``i`` of ``key``."""
    out = {}
    for label, res in results.items():
        y = getattr(res, key)[:, i] if transform is None else transform(res)[:, i]
        out[label] = (res.t, *drawable(y))
    return out


APPLIED_STYLE = {"linestyle": (0, (3.0, 1.5)), "linewidth": 0.9}
"""The applied command beside the commanded one (dashed, the scheme's colour)."""


def _stacked(results: dict, key: str, labels: list[str], title: str, transform=None,
             zoom: tuple[float, float] | None = None, log_panel: bool = False,
             applied: dict | None = None):
    """One panel per column of ``key``; ``zoom = (fraction, longest)`` adds an inset over
    :func:`zoom_window`; ``log_panel`` adds, beside each panel, ``|y|`` on a logarithmic axis;
    ``applied`` (``{label: (n, columns) array}``) is drawn dashed beside its run's curve.
    Double column by default."""
    results = _results(results)
    look = styles(results)
    n = len(labels)
    columns = [_series(results, key, i, transform) for i in range(n)]
    if not any(np.isfinite(y).any() for col in columns for _, y, _, _ in col.values()):
        raise ValueError(f"no finite value of {key} to draw")
    applied = applied or {}
    window = None
    if zoom is not None:
        t0 = min(float(res.t[0]) for res in results.values())
        window = zoom_window(_end_time(results), *zoom, t_start=t0)
        inside = max(int(np.count_nonzero((res.t >= window[0]) & (res.t <= window[1])))
                     for res in results.values())
        if inside < MIN_INSET_SAMPLES:
            window = None
    ncols = 2 if log_panel else 1
    fig, axes = new_figure("double", (0.5 + 1.3 * n, 0.45 + 1.45 * n), n, ncols, sharex=True,
                           squeeze=False, gridspec_kw={"width_ratios": [1.5, 1][:ncols]})
    leads = _leads(results)
    for row, (label_y, col) in enumerate(zip(labels, columns, strict=True)):
        ax = axes[row, 0]
        order, faint = _zorder({k: v[1] for k, v in col.items()}, leads)
        drawn = []
        for label, (t, y, _, _) in col.items():
            idx = decimate(y)
            ax.plot(t[idx], y[idx], label=look[label][0], zorder=order[label],
                    **_line(look[label][1], label in faint))
            drawn.append((t[idx], y[idx]))
            if label in applied:
                ya = drawable(applied[label][:, row])[0]
                ia = decimate(ya)
                ax.plot(t[ia], ya[ia], zorder=order[label] + 0.5,
                        **{**APPLIED_STYLE, "color": look[label][1]["color"]})
                drawn.append((t[ia], ya[ia]))
        _finish_axes(ax, ylabel=label_y)
        _note(ax, sum(v[2] for v in col.values()), sum(v[3] for v in col.values()))
        if window is not None:
            _inset(ax, col, window, order, faint, look, drawn, applied, row)
        if log_panel:
            _log_panel(axes[row, 1], col, order, faint, look, label_y)
    # one legend entry per scheme in its own style (a panel may draw it faint as chattering)
    handles = [Line2D([], [], **{**STYLE, **kw}) for _, kw in look.values()]
    names = [name for name, _ in look.values()]
    for label in applied:
        handles.append(Line2D([], [], **{**APPLIED_STYLE, "color": look[label][1]["color"]}))
        names.append(f"{look[label][0]}, applied")
    legend(fig, handles, names)
    set_title(fig, escape(title))
    for ax in axes[-1]:
        ax.set_xlabel("$t$ (s)")
    return fig


def _line(kw: dict, faint: bool) -> dict:
    """Line keywords; a chattering curve thinner and translucent."""
    if faint:
        return {**kw, "linewidth": 0.5, "alpha": 0.55}
    return {**STYLE, **kw}


def _log_panel(ax, col: dict, order: dict, faint: set, look: dict, label_y: str) -> None:
    for label, (t, y, _, _) in col.items():
        mag = np.maximum(np.abs(y), LOG_FLOOR)
        idx = decimate(mag)
        ax.semilogy(t[idx], mag[idx], zorder=order[label], **_line(look[label][1], label in faint))
    ax.set_ylabel(_magnitude(label_y))
    ax.grid(alpha=0.3, which="both")
    # at most about five decades labelled: a 1e-12 floor would otherwise crowd the axis
    ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(numticks=6))


def _magnitude(label: str) -> str:
    """``"$E_x$ (m)"`` -> ``"$|E_x|$ (m)"``."""
    head, sep, unit = label.partition(" (")
    math = head.startswith("$") and head.endswith("$")
    head = f"$|{head[1:-1]}|$" if math else f"|{head}|"
    return head + (sep + unit if sep else "")


def _zorder(ys: dict, leads: Iterable[object] = ()) -> tuple[dict, set]:
    """``(zorder, chattering)``: the lead schemes on top, then smoother curves over rougher
    ones (a chattering curve would otherwise hide the others); the labels, other than the lead
    schemes', whose total variation exceeds :data:`CHATTER_RATIO` times the smoothest one's are
    chattering (drawn thin and translucent)."""
    tv = {k: float(np.nansum(np.abs(np.diff(v)))) for k, v in ys.items()}
    ranked = sorted(tv.values(), reverse=True)
    order = {k: 2.0 + ranked.index(v) for k, v in tv.items()}
    top = 3.0 + len(tv)
    for i, k in enumerate(k for k in leads if k in order):
        order[k] = top + i
    smoothest = min(tv.values()) if tv else 0.0
    faint = {k for k, v in tv.items()
             if len(tv) > 1 and v > CHATTER_RATIO * max(smoothest, 1e-300) and k not in leads}
    return order, faint


def _inset(ax, col: dict, window: tuple[float, float], order: dict, faint: set,
           look: dict, drawn: list, applied: dict, row: int) -> None:
    """A zoom over ``window`` where it covers none of the curves ``drawn`` on ``ax``."""
    sub = ax.inset_axes(inset_rect(ax, drawn))
    lo, hi = np.inf, -np.inf
    for label, (t, y, _, _) in col.items():
        m = (t >= window[0]) & (t <= window[1])
        tw, yw = t[m], y[m]
        idx = decimate(yw)
        kw = _line(look[label][1], label in faint)
        sub.plot(tw[idx], yw[idx], zorder=order[label],
                 **{**kw, "linewidth": min(kw.get("linewidth", 0.8), 0.8)})
        parts = [yw]
        if label in applied:
            ya = drawable(applied[label][:, row])[0][m]
            sub.plot(tw, ya, zorder=order[label] + 0.5,
                     **{**APPLIED_STYLE, "color": look[label][1]["color"], "linewidth": 0.7})
            parts.append(ya)
        finite = np.concatenate(parts)
        finite = finite[np.isfinite(finite)]
        if finite.size:
            lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if np.isfinite(lo):
        span = hi - lo
        pad = 0.1 * span if span > 0 else max(0.05 * abs(lo), 1e-12)
        sub.set_ylim(lo - pad, hi + pad)
    sub.set_xlim(*window)
    sub.tick_params(labelsize=INSET_TEXT, length=2.0, pad=1.5)
    sub.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3))
    sub.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3))
    sub.yaxis.get_offset_text().set_fontsize(INSET_TEXT)
    sub.grid(alpha=0.3)
    ax.indicate_inset_zoom(sub, edgecolor="0.45", linewidth=0.6)


SLIDING_ZOOM = (1.0 / 12.0, 5.0)
"""Inset of the sliding variable and the estimation error: ``min(T/12, 5 s)`` from ``2T/3``."""
INPUT_ZOOM = (1.0 / 30.0, 2.0)
"""Inset of the command: ``min(T/30, 2 s)`` from ``2T/3``."""

ERROR_LABELS = ["$E_x$ (m)", "$E_y$ (m)", r"$E_\theta$ (rad)"]
SLIDING_LABELS = ["$s_1$ (m)", "$s_2$ (rad)"]
INPUT_LABELS = ["$v$ (m/s)", r"$\omega$ (rad/s)"]
ESTIMATION_LABELS = [r"$d_1 - \hat{d}_1$ (m/s)", r"$d_2 - \hat{d}_2$ (rad/s)"]
GAIN_LABELS = ["$r_1$ (m/s)", "$r_2$ (rad/s)"]


@journal
def figure_errors(results: dict, title: str):
    """Posture errors ``E_x, E_y, E_theta`` of (2.2) (Figures 6, 7, 15), each beside its
    magnitude on a logarithmic axis (the steady state of about 1e-4 m is invisible on the
    linear one)."""
    return _stacked(results, "E", ERROR_LABELS, title, log_panel=True)


@journal
def figure_sliding(results: dict, title: str):
    """Sliding variables ``s_1, s_2`` of (3.1) (Figures 8, 9, 16)."""
    return _stacked(results, "s", SLIDING_LABELS, title, zoom=SLIDING_ZOOM)


@journal
def figure_inputs(results: dict, title: str):
    """Control inputs ``v, omega`` with a zoomed inset of the steady state (Figures 10, 11, 17).

    Where the actuator applied another command than the controller's (limits, faults), the
    applied command is drawn beside the commanded one, dashed in the scheme's colour: the figure
    shows what the robot did, not only what it was told."""
    results = _results(results)
    applied = {label: np.asarray(res.V_applied, dtype=float)
               for label, res in results.items() if _applied_differs(res)}
    return _stacked(results, "V", INPUT_LABELS, title, zoom=INPUT_ZOOM, applied=applied)


def _applied_differs(res) -> bool:
    """Whether the applied command of ``res`` differs from the commanded one anywhere (the
    tolerance of the ``time_saturated`` metric, :data:`etsmc.metrics.SATURATION_TOL`)."""
    from etsmc.metrics import SATURATION_TOL

    V, Va = np.asarray(res.V, dtype=float), np.asarray(res.V_applied, dtype=float)
    if Va is V or Va.shape != V.shape:
        return False
    with np.errstate(invalid="ignore"):
        return bool(np.any(np.abs(Va - V) > SATURATION_TOL * (1.0 + np.abs(V))))


@journal
def figure_estimation_error(results: dict, title: str):
    """Disturbance estimation errors ``d - d_hat`` of the observer (3.22) (Figures 12, 13),
    beside their magnitude on a logarithmic axis."""
    return _stacked(results, "d", ESTIMATION_LABELS, title,
                    transform=lambda r: r.d - r.d_hat, zoom=SLIDING_ZOOM, log_panel=True)


@journal
def figure_gains(results: dict, title: str):
    """Adaptive gains ``r(t)`` of (3.23); only runs whose observer has such gains are drawn
    (the others are named in a note), so the legend lists no scheme without a line."""
    results = _results(results)
    has = {k: r for k, r in results.items() if np.isfinite(np.asarray(r.r, float)).any()}
    if not has:
        raise ValueError("no run has adaptive gains r(t) (observer without (3.23))")
    fig = _stacked(has, "r", GAIN_LABELS, title)
    missing = [styles([k])[k][0] for k in results if k not in has]
    if missing:
        fig.axes[-1].text(0.0, -0.5, "no adaptive gain, not drawn: " + ", ".join(missing),
                          transform=fig.axes[-1].transAxes, va="top", fontsize=NOTE_SIZE,
                          color="0.3")
    return fig


def _over_time(results: dict, heights=(2.3, 2.6)):
    results = _results(results)
    fig, ax = new_figure("double", heights)
    return results, styles(results), fig, ax


@journal
def figure_intervals(results: dict, title: str):
    """Inter-event intervals ``t_{k+1} - t_k`` of the trigger (3.43)-(3.44) against the event
    time (Figure 18); a run with no event after ``t = 0`` has no interval, and the axes say
    so."""
    results, look, fig, ax = _over_time(results)
    any_gap = False
    handles, names = [], []
    for label in [k for k in results if k not in _leads(results)] + _leads(results):
        res = results[label]
        times = res.t[np.asarray(res.event, dtype=bool)]
        gaps = np.diff(times)
        any_gap = any_gap or gaps.size > 0
        idx = decimate(gaps)
        name, kw = look[label]
        ax.plot(times[1:][idx], gaps[idx], ".", ms=2.0, color=kw["color"])
        handles.append(Line2D([], [], ls="", marker=".", ms=6, color=kw["color"]))
        names.append(name)
    if any_gap:
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "no event after the first: no inter-event interval",
                transform=ax.transAxes, ha="center", va="center", fontsize=NOTE_SIZE)
    _finish_axes(ax, "event time $t_k$ (s)", "$t_{k+1} - t_k$ (s)")
    legend(fig, handles, names)
    set_title(fig, escape(title))
    return fig


@journal
def figure_event_count(results: dict, title: str):
    """Cumulative number of events against time (Figure 19); the total in each legend entry."""
    results, look, fig, ax = _over_time(results)
    handles, names = [], []
    leads = _leads(results)
    for z, label in enumerate([k for k in results if k not in leads] + leads):
        res = results[label]
        count = np.cumsum(np.asarray(res.event, dtype=np.float64))
        idx = decimate(count)
        name, kw = look[label]
        total = int(count[-1]) if count.size else 0
        handles += ax.step(res.t[idx], count[idx], where="post", zorder=2 + z,
                           **{**STYLE, **kw})
        names.append(f"{name}: {total}")
    _finish_axes(ax, "$t$ (s)", "transmissions since $t = 0$ (count)")
    legend(fig, handles, names)
    set_title(fig, escape(title))
    return fig


THRESHOLD_SYMBOLS = {"proposed_et": r"$\delta$", "nath_et": r"$\rho$", "periodic": "$T$"}
"""How the trade-off figure labels each scheme's threshold (periodic: the period, s)."""


@journal
def figure_tradeoff(rows: list[dict], title: str, article: dict | None = None,
                    duration: float | None = None):
    """Transmissions against steady-state position error, one curve per scheme, points
    labelled by their threshold (``delta`` of (3.43), ``rho``) or period ``T`` where a label
    overlaps nothing (:func:`etsmc.layout.label_points`). Double column.

    ``article`` is ``{scheme: (transmissions, position error, label)}``: the article's operating
    points, drawn as stars (the label may hold mathtext). ``duration`` (s) names the horizon on
    the transmissions axis.
    """
    fig, ax = new_figure("double", (3.6, 4.2))
    handles, names, notes = [], [], []
    for scheme in ("proposed_et", "periodic", "nath_et"):
        s = SCHEMES[scheme]
        pts = sorted((r["events"], r["position_error"], r["threshold"]) for r in rows
                     if r["scheme"] == scheme and r["status"] == "ok"
                     and _positive(r["events"]) and _positive(r["position_error"]))
        if not pts:
            continue
        x, y, _ = zip(*pts, strict=True)
        handles += ax.loglog(x, y, linestyle=s.linestyle, marker=s.marker, color=s.color, ms=3.5,
                             lw=1.0, zorder=5 if s.lead else 3)  # the proposed rule on top
        names.append(s.name)
        notes += [PointLabel(xi, yi, f"{THRESHOLD_SYMBOLS[scheme]}={ti:.3g}", s.color)
                  for xi, yi, ti in _spread(pts, LABELLED_POINTS)]
    for scheme, (events, err, text) in (article or {}).items():
        if _positive(events) and _positive(err):
            color = SCHEMES[scheme].color if scheme in SCHEMES else "k"
            handles += ax.loglog([events], [err], "*", ms=10, color=color, markeredgecolor="k",
                                 mew=0.5, zorder=30)
            names.append(text)
    if not ax.lines:
        ax.text(0.5, 0.5, "no finished run with a positive count and error",
                transform=ax.transAxes, ha="center", va="center", fontsize=NOTE_SIZE)
    horizon = f" in {duration:g} s" if duration else " per run"
    _finish_axes(ax, f"transmissions{horizon} (count)",
                 r"steady-state position error $\max\,\sqrt{E_x^2 + E_y^2}$ (m)")
    ax.grid(alpha=0.12, which="minor")
    ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    legend(fig, handles, names, ncol=1 if is_single(fig) else 2)
    set_title(fig, escape(title))
    label_points(ax, notes)
    return fig


LABELLED_POINTS = 6
"""Most points labelled with their threshold per curve of the trade-off figure."""


def _spread(pts: list, n: int) -> list:
    """At most ``n`` of ``pts``, evenly spread, the first and the last included."""
    if len(pts) <= n:
        return pts
    keep = np.unique(np.round(np.linspace(0, len(pts) - 1, n)).astype(int))
    return [pts[i] for i in keep]


def _positive(x) -> bool:
    return x is not None and bool(np.isfinite(x)) and x > 0


RUN_FIGURES = (("position", figure_position, "robot position"),
               ("errors", figure_errors, "posture error"),
               ("sliding", figure_sliding, "sliding variable"),
               ("inputs", figure_inputs, "control input"),
               ("estimation", figure_estimation_error, "estimation error"))
"""Figures of one run: file stem, function, title suffix."""
EVENT_FIGURES = (("intervals", figure_intervals, "inter-event intervals"),
                 ("events", figure_event_count, "triggered times"))
"""Figures of an event-triggered (or sampled) run."""


def save_all(results, directory: str | Path, name: str, events: bool | None = None,
             formats: str | Iterable[str] | None = None,
             dpi: float | None = None) -> list[tuple[Path, str | None]]:
    """Write the figures of a run into ``directory``; never raises for a figure.

    ``results`` is ``{label: Result}`` (or one :class:`~etsmc.result.Result`); ``name`` goes into
    the titles only (file names are fixed: ``position``, ``errors``, ``sliding``, ``inputs``,
    ``estimation``, and with ``events`` ``intervals`` and ``events``, each with the suffix of
    every format of ``formats``, by default those of :func:`output_options`). ``events=None``
    draws the event figures when some run sent fewer samples than it logged. Returns
    ``[(path, None)]`` for a written file and ``[(path, reason)]`` for a skipped one (one entry
    per figure and format); a skipped figure's files left by an earlier run are removed so that
    the directory never shows a figure of another run.
    """
    directory = Path(directory)
    formats = parse_formats(formats) if formats is not None else current_formats()
    if isinstance(results, Result):
        results = {name: results}
    if events is None:
        events = any(len(r.event) and not np.all(r.event) for r in results.values())
    todo = RUN_FIGURES + (EVENT_FIGURES if events else ())
    out: list[tuple[Path, str | None]] = []
    for stem, fn, what in todo:
        paths = [directory / f"{stem}.{fmt}" for fmt in formats]
        before = set(plt.get_fignums())
        try:
            save(fn(results, f"{name}: {what}"), paths[0], formats=formats, dpi=dpi)
        except ValueError as exc:
            reason = str(exc)
        except Exception as exc:  # a figure must not cost the run its other outputs
            reason = f"{type(exc).__name__}: {exc}"
        else:
            out.extend((p, None) for p in paths)
            continue
        out.extend((p, reason) for p in paths)
        for num in set(plt.get_fignums()) - before:
            plt.close(num)
        for p in paths:
            p.unlink(missing_ok=True)
    return out
