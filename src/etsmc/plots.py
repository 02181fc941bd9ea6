"""Figures as pure functions of results (matplotlib, Agg backend), numbered as in the article.

Every function takes ``{label: Result}`` so that the same figure holds one controller or several.
A label that names a scheme of :data:`SCHEMES` (its key, such as ``"proposed_et"``, or its name)
is drawn under that scheme's name, colour and line style in every figure; any other label is
drawn literally in a colour no scheme uses.

Style (every figure):

- axis labels are mathematics (mathtext) with their units: ``$E_\\theta$ (rad)``,
  ``$t_{k+1} - t_k$ (s)``, ``$d_1 - \\hat{d}_1$ (m/s)``;
- the posture error figure has, beside each error, a logarithmic ``|E|`` panel, so that the
  steady-state error (about 1e-4 m in Experiment 1) is visible next to the 1 m transient;
- curves are drawn smoothest on top; a chattering curve (far larger total variation than the
  smoothest one) is drawn underneath, thinner and translucent, so it hides nothing;
- files are written in every format of :data:`FORMATS` asked for (``png``, ``pdf``, ``svg``) at
  the chosen dpi (:func:`save`, :func:`save_all`, or :func:`output_options` around code that
  saves figures), with the figure's title in the file's metadata.

Every figure draws any run: of any length, diverged or not, with any name.

- Zoom insets cover a window placed by the run's length ``T`` (:func:`zoom_window`):
  ``[2T/3, 2T/3 + min(T/12, 5 s)]`` for the sliding variable and the estimation error,
  ``[2T/3, 2T/3 + min(T/30, 2 s)]`` for the command (for the article's 60 s runs: 40-45 s and
  40-42 s); a run too short to hold ``MIN_INSET_SAMPLES`` samples in its window gets no inset.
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
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from mpl_toolkits.axes_grid1.inset_locator import inset_axes, mark_inset

from etsmc.functions import pi_, psi, psi_coefficients
from etsmc.result import Result, atomic_path

STYLE = {"linewidth": 1.2}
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
MAX_INCHES = 40.0
"""Largest side of a saved figure; a tight bounding box beyond it is not used."""
FORMATS = ("png", "pdf", "svg")
"""File formats :func:`save` writes."""
DEFAULT_DPI = 150
"""Resolution of PNG files unless told otherwise (vector formats ignore it except for images)."""
CHATTER_RATIO = 5.0
"""A curve whose total variation exceeds this many times the smoothest one's is chattering."""

_OPTIONS: dict = {"formats": ("png",), "dpi": DEFAULT_DPI}


@dataclass(frozen=True)
class Scheme:
    """How one scheme is named and drawn in every figure."""

    name: str
    """Legend name (may hold mathtext)."""
    color: str
    linestyle: str = "-"
    marker: str = "o"


SCHEMES: dict[str, Scheme] = {
    # Okabe-Ito colours: distinguishable with every common colour-vision deficiency
    "proposed": Scheme("Proposed (3.29) + observer (3.22)", "#0072B2", "-", "o"),
    "fsmc_do1": Scheme("FSMC (4.1)-(4.4) + Do1", "#D55E00", "-", "s"),
    "fc_do2": Scheme("FC (4.5)-(4.6) + Do2", "#009E73", "--", "^"),
    "proposed_et": Scheme("Proposed ET (3.42)-(3.44)", "#0072B2", "-", "o"),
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
REFERENCE_STYLE = {"color": "0.35", "linestyle": "--", "linewidth": 1.0}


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


@contextlib.contextmanager
def output_options(formats: str | Iterable[str] | None = None,
                   dpi: float | None = None) -> Iterator[None]:
    """Within the block, :func:`save` writes ``formats`` at ``dpi`` unless told otherwise (so
    that the experiments' figures follow the command line's ``--format`` and ``--dpi``)."""
    before = dict(_OPTIONS)
    if formats is not None:
        _OPTIONS["formats"] = parse_formats(formats)
    if dpi is not None:
        _OPTIONS["dpi"] = check_dpi(dpi)
    try:
        yield
    finally:
        _OPTIONS.clear()
        _OPTIONS.update(before)


def current_formats() -> tuple[str, ...]:
    """The formats :func:`save` writes by default now."""
    return tuple(_OPTIONS["formats"])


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
    parts = []
    if nonfinite:
        parts.append(f"{nonfinite} non-finite samples not drawn")
    if clipped:
        parts.append(f"{clipped} samples beyond +-{CLIP:.0e} drawn at the limit")
    if parts:
        ax.text(0.01, 0.02, "; ".join(parts), transform=ax.transAxes, fontsize=6, color="0.3")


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
    """The title a figure shows (its suptitle, else its first axes' title), unescaped."""
    sup = getattr(fig, "_suptitle", None)
    text = sup.get_text() if sup is not None else (fig.axes[0].get_title() if fig.axes else "")
    return text.replace(r"\$", "$")


def save(fig, path: str | Path, formats: str | Iterable[str] | None = None,
         dpi: float | None = None) -> Path:
    """Save ``fig`` atomically in each of ``formats`` and close it; return the first file.

    ``path``'s suffix is replaced by each format's (``figure06.png`` -> ``figure06.pdf``, ...);
    ``formats`` and ``dpi`` default to those of :func:`output_options` (PNG at
    :data:`DEFAULT_DPI`). The figure's title goes into each file's metadata. The bounding box is
    the tight one unless that would exceed :data:`MAX_INCHES` on a side (an artist placed far
    outside the axes), in which case the figure's own size is kept. A character the font lacks
    (in a run's name) is drawn as a box, without a warning.
    """
    path = Path(path)
    formats = parse_formats(formats) if formats is not None else current_formats()
    dpi = check_dpi(dpi) if dpi is not None else _OPTIONS["dpi"]
    written = []
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Glyph .* missing from font")
            bbox = fig.get_tightbbox(fig.canvas.get_renderer())
            sane = (bbox is not None and np.all(np.isfinite(bbox.extents))
                    and bbox.width <= MAX_INCHES and bbox.height <= MAX_INCHES)
            title = figure_title(fig)
            for fmt in formats:
                target = path.with_suffix(f".{fmt}")
                meta = {"Title": title} if title else {}
                if fmt == "svg":
                    meta["Date"] = None  # the same figure gives the same file
                with atomic_path(target) as tmp:
                    fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta,
                                bbox_inches=bbox.padded(0.1) if sane else None)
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


def figure_psi(xi: float = 0.5, alpha3: float = 1.0, derivative: bool = False):
    """Figure 1 (``Psi``) or Figure 2 (its derivative ``Pi``), Remark 1's ``xi = 0.5, alpha_3 = 1``."""
    c = psi_coefficients(xi, alpha3)
    x = np.linspace(-3.0, 3.0, 2001)
    fn = pi_ if derivative else psi
    y = np.array([fn(v, c) for v in x])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(x, y, color=SCHEMES["proposed"].color, **STYLE)
    for b in (-1.0, -xi, xi, 1.0):
        ax.axvline(b, color="0.8", linewidth=0.8, linestyle="--")
    _finish_axes(ax, "$x$ (dimensionless)",
                 r"$\Pi(x) = \mathrm{d}\Psi/\mathrm{d}x$" if derivative else r"$\Psi(x)$")
    ax.set_title((r"Figure 2. Derivative $\Pi$ of $\Psi$ (3.5)" if derivative
                  else r"Figure 1. Transition function $\Psi(x)$ (2.5)")
                 + "\n" + rf"$\xi = {xi:g}$, $\alpha_3 = {alpha3:g}$; dashed: $\pm\xi$, $\pm 1$",
                 fontsize=10)
    return fig


def figure_position(results: dict, title: str):
    """Robot path and reference in the plane (Figures 4, 5, 14); start and end marked."""
    results = _results(results)
    look = styles(results)
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    first = next(iter(results.values()))
    drawn = 0
    bad = clipped = 0
    curves = [(None, first.q_ref), *((k, r.q) for k, r in results.items())]
    for z, (label, q) in enumerate(curves):
        x, bx, cx = drawable(q[:, 0])
        y, by, cy = drawable(q[:, 1])
        bad, clipped = bad + bx + by, clipped + cx + cy
        idx = decimate(x, y)
        drawn += int(np.count_nonzero(np.isfinite(x) & np.isfinite(y)))
        if label is None:
            ax.plot(x[idx], y[idx], label="reference", zorder=10, **REFERENCE_STYLE)
            continue
        name, kw = look[label]
        ax.plot(x[idx], y[idx], label=name, zorder=2 + z, **{**STYLE, **kw})
        ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
        if ok.size:
            ax.plot(x[ok[0]], y[ok[0]], "o", ms=4, color=kw["color"], zorder=20)
            ax.plot(x[ok[-1]], y[ok[-1]], "s", ms=4, color=kw["color"], zorder=20)
    if drawn == 0:
        plt.close(fig)
        raise ValueError("no finite position to draw")
    _finish_axes(ax, "$x$ (m)", "$y$ (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(escape(title) + "\n(circle: start, square: end)", fontsize=10)
    ax.legend(fontsize=8)
    _note(ax, bad, clipped)
    return fig


def _series(results: dict, key: str, i: int, transform) -> dict:
    """``{label: (t, y_drawn, n_nonfinite, n_clipped)}`` of column ``i`` of ``key``."""
    out = {}
    for label, res in results.items():
        y = getattr(res, key)[:, i] if transform is None else transform(res)[:, i]
        out[label] = (res.t, *drawable(y))
    return out


def _stacked(results: dict, key: str, labels: list[str], title: str, transform=None,
             zoom: tuple[float, float] | None = None, log_panel: bool = False):
    """One panel per column of ``key``; ``zoom = (fraction, longest)`` adds an inset over
    :func:`zoom_window`; ``log_panel`` adds, beside each panel, ``|y|`` on a logarithmic axis."""
    results = _results(results)
    look = styles(results)
    n = len(labels)
    columns = [_series(results, key, i, transform) for i in range(n)]
    if not any(np.isfinite(y).any() for col in columns for _, y, _, _ in col.values()):
        raise ValueError(f"no finite value of {key} to draw")
    window = None
    if zoom is not None:
        t0 = min(float(res.t[0]) for res in results.values())
        window = zoom_window(_end_time(results), *zoom, t_start=t0)
        inside = max(int(np.count_nonzero((res.t >= window[0]) & (res.t <= window[1])))
                     for res in results.values())
        if inside < MIN_INSET_SAMPLES:
            window = None
    ncols = 2 if log_panel else 1
    fig, axes = plt.subplots(n, ncols, figsize=(7 + 4.5 * (ncols - 1), 2.2 * n), sharex=True,
                             squeeze=False, gridspec_kw={"width_ratios": [1.5, 1][:ncols]})
    for row, (label_y, col) in enumerate(zip(labels, columns, strict=True)):
        ax = axes[row, 0]
        order, faint = _zorder({k: v[1] for k, v in col.items()})
        for label, (t, y, _, _) in col.items():
            idx = decimate(y)
            name, kw = look[label]
            ax.plot(t[idx], y[idx], label=name, zorder=order[label],
                    **_line(kw, label in faint))
        _finish_axes(ax, ylabel=label_y)
        _note(ax, sum(v[2] for v in col.values()), sum(v[3] for v in col.values()))
        if window is not None:
            _inset(ax, col, window, order, faint, look)
        if log_panel:
            _log_panel(axes[row, 1], col, order, faint, look, label_y)
    axes[0, 0].set_title(escape(title), pad=22)
    # one legend entry per scheme in its own style (a panel may draw it faint as chattering)
    handles = [Line2D([], [], **{**STYLE, **kw}) for _, kw in look.values()]
    axes[0, 0].legend(handles, [name for name, _ in look.values()], fontsize=8,
                      loc="lower center", bbox_to_anchor=(0.5 + 0.2 * (ncols - 1), 1.0),
                      ncol=min(len(results), 3), frameon=False)
    for ax in axes[-1]:
        ax.set_xlabel("$t$ (s)")
    return fig


def _line(kw: dict, faint: bool) -> dict:
    """Line keywords; a chattering curve thinner and translucent."""
    if faint:
        return {**kw, "linewidth": 0.6, "alpha": 0.45}
    return {**STYLE, **kw}


def _log_panel(ax, col: dict, order: dict, faint: set, look: dict, label_y: str) -> None:
    for label, (t, y, _, _) in col.items():
        mag = np.maximum(np.abs(y), LOG_FLOOR)
        idx = decimate(mag)
        ax.semilogy(t[idx], mag[idx], zorder=order[label], **_line(look[label][1], label in faint))
    ax.set_ylabel(_magnitude(label_y))
    ax.grid(alpha=0.3, which="both")


def _magnitude(label: str) -> str:
    """``"$E_x$ (m)"`` -> ``"$|E_x|$ (m)"``."""
    head, sep, unit = label.partition(" (")
    math = head.startswith("$") and head.endswith("$")
    head = f"$|{head[1:-1]}|$" if math else f"|{head}|"
    return head + (sep + unit if sep else "")


def _zorder(ys: dict) -> tuple[dict, set]:
    """``(zorder, chattering)``: smoother curves on top (a chattering curve would otherwise hide
    the others), and the labels whose total variation exceeds :data:`CHATTER_RATIO` times the
    smoothest one's (drawn thin and translucent)."""
    tv = {k: float(np.nansum(np.abs(np.diff(v)))) for k, v in ys.items()}
    ranked = sorted(tv.values(), reverse=True)
    order = {k: 2.0 + ranked.index(v) for k, v in tv.items()}
    smoothest = min(tv.values()) if tv else 0.0
    faint = {k for k, v in tv.items()
             if len(tv) > 1 and v > CHATTER_RATIO * max(smoothest, 1e-300)}
    return order, faint


def _inset(ax, col: dict, window: tuple[float, float], order: dict, faint: set,
           look: dict) -> None:
    sub = inset_axes(ax, width="35%", height="45%", loc="center right", borderpad=1.0)
    lo, hi = np.inf, -np.inf
    for label, (t, y, _, _) in col.items():
        m = (t >= window[0]) & (t <= window[1])
        tw, yw = t[m], y[m]
        idx = decimate(yw)
        kw = _line(look[label][1], label in faint)
        sub.plot(tw[idx], yw[idx], zorder=order[label],
                 **{**kw, "linewidth": min(kw.get("linewidth", 0.8), 0.8)})
        finite = yw[np.isfinite(yw)]
        if finite.size:
            lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if np.isfinite(lo):
        span = hi - lo
        pad = 0.1 * span if span > 0 else max(0.05 * abs(lo), 1e-12)
        sub.set_ylim(lo - pad, hi + pad)
    sub.set_xlim(*window)
    sub.tick_params(labelsize=6)
    sub.set_title(f"zoom {window[0]:.3g}-{window[1]:.3g} s", fontsize=6, pad=2)
    mark_inset(ax, sub, loc1=2, loc2=4, fc="none", ec="0.6")


SLIDING_ZOOM = (1.0 / 12.0, 5.0)
"""Inset of the sliding variable and the estimation error: ``min(T/12, 5 s)`` from ``2T/3``."""
INPUT_ZOOM = (1.0 / 30.0, 2.0)
"""Inset of the command: ``min(T/30, 2 s)`` from ``2T/3``."""

ERROR_LABELS = ["$E_x$ (m)", "$E_y$ (m)", r"$E_\theta$ (rad)"]
SLIDING_LABELS = ["$s_1$ (m)", "$s_2$ (rad)"]
INPUT_LABELS = ["$v$ (m/s)", r"$\omega$ (rad/s)"]
ESTIMATION_LABELS = [r"$d_1 - \hat{d}_1$ (m/s)", r"$d_2 - \hat{d}_2$ (rad/s)"]
GAIN_LABELS = ["$r_1$ (m/s)", "$r_2$ (rad/s)"]


def figure_errors(results: dict, title: str):
    """Posture errors ``E_x, E_y, E_theta`` (Figures 6, 7, 15), each beside its magnitude on a
    logarithmic axis (the steady state of about 1e-4 m is invisible on the linear one)."""
    return _stacked(results, "E", ERROR_LABELS, title, log_panel=True)


def figure_sliding(results: dict, title: str):
    """Sliding variables ``s_1, s_2`` (Figures 8, 9, 16)."""
    return _stacked(results, "s", SLIDING_LABELS, title, zoom=SLIDING_ZOOM)


def figure_inputs(results: dict, title: str):
    """Control inputs ``v, omega`` with a zoomed inset of the steady state (Figures 10, 11, 17).

    Where the actuator applied another command than the controller's (limits, faults), the
    applied command is drawn beside the commanded one, dashed in the scheme's colour: the figure
    shows what the robot did, not only what it was told."""
    fig = _stacked(results, "V", INPUT_LABELS, title, zoom=INPUT_ZOOM)
    results = _results(results)
    look = styles(results)
    applied = {label: res for label, res in results.items() if _applied_differs(res)}
    if not applied:
        return fig
    panels = fig.axes[:len(INPUT_LABELS)]  # the subplots come first, their insets after
    for label, res in applied.items():
        name, kw = look[label]
        for i, ax in enumerate(panels):
            y = np.asarray(res.V_applied[:, i], dtype=float)
            idx = decimate(y)
            ax.plot(res.t[idx], y[idx], ls="--", lw=1.1, color=kw["color"], zorder=5,
                    label=f"{name}, applied")
    legend = panels[0].get_legend()
    handles = list(legend.legend_handles) + [
        Line2D([], [], ls="--", lw=1.1, color=look[k][1]["color"]) for k in applied]
    labels = [x.get_text() for x in legend.get_texts()] + [f"{look[k][0]}, applied"
                                                             for k in applied]
    panels[0].legend(handles, labels, fontsize=8, loc="lower center",
                     bbox_to_anchor=(0.5, 1.0), ncol=min(len(labels), 3), frameon=False)
    return fig


def _applied_differs(res) -> bool:
    """Whether the applied command of ``res`` differs from the commanded one anywhere (the
    tolerance of the ``time_saturated`` metric, :data:`etsmc.metrics.SATURATION_TOL`)."""
    from etsmc.metrics import SATURATION_TOL

    V, Va = np.asarray(res.V, dtype=float), np.asarray(res.V_applied, dtype=float)
    if Va is V or Va.shape != V.shape:
        return False
    with np.errstate(invalid="ignore"):
        return bool(np.any(np.abs(Va - V) > SATURATION_TOL * (1.0 + np.abs(V))))


def figure_estimation_error(results: dict, title: str):
    """Disturbance estimation errors ``d - d_hat`` (Figures 12, 13), beside their magnitude on a
    logarithmic axis."""
    return _stacked(results, "d", ESTIMATION_LABELS, title,
                    transform=lambda r: r.d - r.d_hat, zoom=SLIDING_ZOOM, log_panel=True)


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
        fig.axes[-1].text(0.0, -0.45, "no adaptive gain, not drawn: " + ", ".join(missing),
                          transform=fig.axes[-1].transAxes, fontsize=7, color="0.3")
    return fig


def figure_intervals(results: dict, title: str):
    """Inter-event intervals against the event time (Figure 18); a run with no event after
    ``t = 0`` has no interval, and the axes say so."""
    results = _results(results)
    look = styles(results)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    any_gap = False
    for label, res in results.items():
        times = res.t[np.asarray(res.event, dtype=bool)]
        gaps = np.diff(times)
        any_gap = any_gap or gaps.size > 0
        idx = decimate(gaps)
        name, kw = look[label]
        ax.plot(times[1:][idx], gaps[idx], ".", ms=2.5, label=name, color=kw["color"])
    if any_gap:
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "no event after the first: no inter-event interval",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
    _finish_axes(ax, "event time $t_k$ (s)", "$t_{k+1} - t_k$ (s)")
    ax.set_title(escape(title))
    ax.legend(fontsize=8, markerscale=3)
    return fig


def figure_event_count(results: dict, title: str):
    """Cumulative number of events against time (Figure 19); the total at the end of each line."""
    results = _results(results)
    look = styles(results)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for label, res in results.items():
        count = np.cumsum(np.asarray(res.event, dtype=np.float64))
        idx = decimate(count)
        name, kw = look[label]
        total = int(count[-1]) if count.size else 0
        ax.step(res.t[idx], count[idx], where="post", label=f"{name}: {total}", **{**STYLE, **kw})
    _finish_axes(ax, "$t$ (s)", "transmissions since $t = 0$ (count)")
    ax.set_title(escape(title))
    ax.legend(fontsize=8)
    return fig


THRESHOLD_SYMBOLS = {"proposed_et": r"$\delta$", "nath_et": r"$\rho$", "periodic": "$T$"}
"""How the trade-off figure labels each scheme's threshold (periodic: the period, s)."""


def figure_tradeoff(rows: list[dict], title: str, article: dict | None = None,
                    duration: float | None = None):
    """Transmissions against steady-state position error, one curve per scheme, each point
    labelled by its threshold (``delta``, ``rho``) or period ``T``.

    ``article`` is ``{scheme: (transmissions, position error, label)}``: the article's operating
    points, drawn as stars (the label may hold mathtext). ``duration`` (s) names the horizon on the transmissions axis.
    """
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for scheme in ("proposed_et", "periodic", "nath_et"):
        s = SCHEMES[scheme]
        pts = sorted((r["events"], r["position_error"], r["threshold"]) for r in rows
                     if r["scheme"] == scheme and r["status"] == "ok"
                     and _positive(r["events"]) and _positive(r["position_error"]))
        if not pts:
            continue
        x, y, _ = zip(*pts, strict=True)
        ax.loglog(x, y, linestyle=s.linestyle, marker=s.marker, color=s.color, ms=4,
                  label=s.name)
        below = scheme == "periodic"  # periodic points lie near the proposed ones: label below
        for xi, yi, ti in _spread(pts, LABELLED_POINTS):
            ax.annotate(f"{THRESHOLD_SYMBOLS[scheme]}={ti:.3g}", (xi, yi), fontsize=6.5,
                        color=s.color, xytext=(-4, -9) if below else (4, 3),
                        ha="right" if below else "left", textcoords="offset points")
    for scheme, (events, err, text) in (article or {}).items():
        if _positive(events) and _positive(err):
            color = SCHEMES[scheme].color if scheme in SCHEMES else "k"
            ax.loglog([events], [err], "*", ms=12, color=color, markeredgecolor="k", zorder=30,
                      label=text)
    if not ax.lines:
        ax.text(0.5, 0.5, "no finished run with a positive count and error",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
    horizon = f" in {duration:g} s" if duration else " per run"
    _finish_axes(ax, f"transmissions{horizon} (count)",
                 r"steady-state position error $\max\,\sqrt{E_x^2 + E_y^2}$ (m)")
    ax.grid(alpha=0.3, which="both")
    ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_title(escape(title))
    if ax.lines:
        ax.legend(fontsize=7)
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
