"""Figures as pure functions of results (matplotlib, Agg backend), numbered as in the article.

Every function takes ``{label: Result}`` so that the same figure holds one controller or several.

Every figure draws any run: of any length, diverged or not, with any name.

- Zoom insets cover a window placed by the run's length ``T`` (:func:`zoom_window`):
  ``[2T/3, 2T/3 + min(T/12, 5 s)]`` for the sliding variable and the estimation error,
  ``[2T/3, 2T/3 + min(T/30, 2 s)]`` for the command (for the article's 60 s runs: 40-45 s and
  40-42 s); a run too short to hold ``MIN_INSET_SAMPLES`` samples in its window gets no inset.
- Titles, axis labels and legend labels are escaped (:func:`escape`): a ``$`` is drawn as a
  dollar sign, never as mathtext, a label starting with ``_`` is still shown, non-printable
  characters become ``?`` and long texts are shortened.
- Drawn values are made finite (:func:`drawable`): ``NaN`` and infinite samples are left out
  (a gap in the curve), finite values beyond ``+-CLIP`` are drawn at ``+-CLIP``; the axes say
  so. Curves longer than ``MAX_POINTS`` samples are decimated for drawing only, keeping the
  minimum and the maximum of every bucket of consecutive samples (:func:`decimate`), so peaks
  and chattering envelopes are drawn as they are.
- A figure that cannot be drawn (no result, a run with no sample, no finite value at all)
  raises ``ValueError`` with the reason; :func:`save_all` turns that into a skipped figure.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.axes_grid1.inset_locator import inset_axes, mark_inset

from etsmc.functions import pi_, psi, psi_coefficients
from etsmc.result import Result, atomic_path

STYLE = {"linewidth": 1.2}
CLIP = 1e30
"""Finite values beyond ``+-CLIP`` are drawn at ``+-CLIP``."""
MAX_POINTS = 8000
"""Longest curve drawn as is; longer ones are decimated (min and max per bucket)."""
MIN_INSET_SAMPLES = 10
"""Fewest samples in the zoom window for an inset to be drawn."""
TEXT_CHARS = 160
"""Longest title or label drawn; longer ones are shortened."""
MAX_INCHES = 40.0
"""Largest side of a saved figure; a tight bounding box beyond it is not used."""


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


def save(fig, path: str | Path) -> Path:
    """Save ``fig`` as PNG atomically and close it.

    The bounding box is the tight one unless that would exceed :data:`MAX_INCHES` on a side
    (an artist placed far outside the axes), in which case the figure's own size is kept. A
    character the font lacks (in a run's name) is drawn as a box, without a warning.
    """
    path = Path(path)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Glyph .* missing from font")
            bbox = fig.get_tightbbox(fig.canvas.get_renderer())
            sane = (bbox is not None and np.all(np.isfinite(bbox.extents))
                    and bbox.width <= MAX_INCHES and bbox.height <= MAX_INCHES)
            with atomic_path(path) as tmp:
                fig.savefig(tmp, format="png", dpi=120,
                            bbox_inches=bbox.padded(0.1) if sane else None)
    finally:
        plt.close(fig)
    return path


def figure_psi(xi: float = 0.5, alpha3: float = 1.0, derivative: bool = False):
    """Figure 1 (``Psi``) or Figure 2 (its derivative ``Pi``), Remark 1's ``xi = 0.5, alpha_3 = 1``."""
    c = psi_coefficients(xi, alpha3)
    x = np.linspace(-3.0, 3.0, 2001)
    fn = pi_ if derivative else psi
    y = np.array([fn(v, c) for v in x])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(x, y, **STYLE)
    for b in (-1.0, -xi, xi, 1.0):
        ax.axvline(b, color="0.8", linewidth=0.8, linestyle="--")
    ax.set_xlabel("x")
    ax.set_ylabel("dPsi/dx = Pi(x)" if derivative else "Psi(x)")
    ax.set_title(("Figure 2. Derivative of Psi" if derivative else "Figure 1. Psi(x)")
                 + f" (xi = {xi:g}, alpha_3 = {alpha3:g})")
    ax.grid(alpha=0.3)
    return fig


def figure_position(results: dict, title: str):
    """Robot path and reference in the plane (Figures 4, 5, 14)."""
    results = _results(results)
    fig, ax = plt.subplots(figsize=(5, 5))
    first = next(iter(results.values()))
    drawn = 0
    bad = clipped = 0
    curves = [(None, first.q_ref), *((k, r.q) for k, r in results.items())]
    for label, q in curves:
        x, bx, cx = drawable(q[:, 0])
        y, by, cy = drawable(q[:, 1])
        bad, clipped = bad + bx + by, clipped + cx + cy
        idx = decimate(x, y)
        drawn += int(np.count_nonzero(np.isfinite(x) & np.isfinite(y)))
        if label is None:
            ax.plot(x[idx], y[idx], "k--", label="reference", linewidth=1.0)
        else:
            ax.plot(x[idx], y[idx], label=_label(label), **STYLE)
    if drawn == 0:
        plt.close(fig)
        raise ValueError("no finite position to draw")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(escape(title))
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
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
             zoom: tuple[float, float] | None = None):
    """One panel per column of ``key``; ``zoom = (fraction, longest)`` adds an inset over
    :func:`zoom_window`."""
    results = _results(results)
    n = len(labels)
    n_res = len(results)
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
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.2 * n), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, label_y, col in zip(axes, labels, columns, strict=True):
        order = _zorder({k: v[1] for k, v in col.items()})
        for label, (t, y, _, _) in col.items():
            idx = decimate(y)
            ax.plot(t[idx], y[idx], label=_label(label), zorder=order[label], **STYLE)
        ax.set_ylabel(escape(label_y))
        ax.grid(alpha=0.3)
        _note(ax, sum(v[2] for v in col.values()), sum(v[3] for v in col.values()))
        if window is not None:
            _inset(ax, col, window, order)
    axes[0].set_title(escape(title), pad=22)
    axes[0].legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=n_res,
                   frameon=False)
    axes[-1].set_xlabel("t (s)")
    return fig


def _zorder(ys: dict) -> dict:
    """Smoother curves on top: a chattering curve would otherwise hide the others."""
    tv = {k: float(np.nansum(np.abs(np.diff(v)))) for k, v in ys.items()}
    ranked = sorted(tv.values(), reverse=True)
    return {k: 2.0 + ranked.index(v) for k, v in tv.items()}


def _inset(ax, col: dict, window: tuple[float, float], order: dict) -> None:
    sub = inset_axes(ax, width="35%", height="45%", loc="center right", borderpad=1.0)
    lo, hi = np.inf, -np.inf
    for label, (t, y, _, _) in col.items():
        m = (t >= window[0]) & (t <= window[1])
        tw, yw = t[m], y[m]
        idx = decimate(yw)
        sub.plot(tw[idx], yw[idx], linewidth=0.8, zorder=order[label])
        finite = yw[np.isfinite(yw)]
        if finite.size:
            lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if np.isfinite(lo):
        span = hi - lo
        pad = 0.1 * span if span > 0 else max(0.05 * abs(lo), 1e-12)
        sub.set_ylim(lo - pad, hi + pad)
    sub.set_xlim(*window)
    sub.tick_params(labelsize=6)
    mark_inset(ax, sub, loc1=2, loc2=4, fc="none", ec="0.6")


SLIDING_ZOOM = (1.0 / 12.0, 5.0)
"""Inset of the sliding variable and the estimation error: ``min(T/12, 5 s)`` from ``2T/3``."""
INPUT_ZOOM = (1.0 / 30.0, 2.0)
"""Inset of the command: ``min(T/30, 2 s)`` from ``2T/3``."""


def figure_errors(results: dict, title: str):
    """Posture errors ``E_x, E_y, E_theta`` (Figures 6, 7, 15)."""
    return _stacked(results, "E", ["E_x (m)", "E_y (m)", "E_theta (rad)"], title)


def figure_sliding(results: dict, title: str):
    """Sliding variables ``s_1, s_2`` (Figures 8, 9, 16)."""
    return _stacked(results, "s", ["s_1", "s_2"], title, zoom=SLIDING_ZOOM)


def figure_inputs(results: dict, title: str):
    """Control inputs ``v, omega`` with a zoomed inset of the steady state (Figures 10, 11, 17)."""
    return _stacked(results, "V", ["v (m/s)", "omega (rad/s)"], title, zoom=INPUT_ZOOM)


def figure_estimation_error(results: dict, title: str):
    """Disturbance estimation errors ``d - d_hat`` (Figures 12, 13)."""
    return _stacked(results, "d", ["d_1 - d_hat_1", "d_2 - d_hat_2"], title,
                    transform=lambda r: r.d - r.d_hat, zoom=SLIDING_ZOOM)


def figure_gains(results: dict, title: str):
    """Adaptive gains ``r(t)`` of (3.23)."""
    return _stacked(results, "r", ["r_1", "r_2"], title)


def figure_intervals(results: dict, title: str):
    """Inter-event intervals against the event time (Figure 18); a run with no event after
    ``t = 0`` has no interval, and the axes say so."""
    results = _results(results)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    any_gap = False
    for label, res in results.items():
        times = res.t[np.asarray(res.event, dtype=bool)]
        gaps = np.diff(times)
        any_gap = any_gap or gaps.size > 0
        idx = decimate(gaps)
        ax.plot(times[1:][idx], gaps[idx], ".", ms=2.5, label=_label(label))
    if any_gap:
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "no event after the first: no inter-event interval",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("t_{k+1} - t_k (s)")
    ax.set_title(escape(title))
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def figure_event_count(results: dict, title: str):
    """Cumulative number of events against time (Figure 19)."""
    results = _results(results)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for label, res in results.items():
        count = np.cumsum(np.asarray(res.event, dtype=np.float64))
        idx = decimate(count)
        ax.step(res.t[idx], count[idx], where="post", label=_label(label), **STYLE)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("events")
    ax.set_title(escape(title))
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def figure_tradeoff(rows: list[dict], title: str):
    """Transmissions against steady-state position error, one curve per scheme."""
    fig, ax = plt.subplots(figsize=(6, 4))
    names = {"proposed_et": "proposed ET (3.43)-(3.44)", "nath_et": "Nath (reconstruction)",
             "periodic": "periodic sampling, proposed controller"}
    for scheme, style in (("proposed_et", "-o"), ("periodic", "--s"), ("nath_et", "-^")):
        pts = sorted((r["events"], r["position_error"]) for r in rows
                     if r["scheme"] == scheme and r["status"] == "ok"
                     and _positive(r["events"]) and _positive(r["position_error"]))
        if pts:
            ax.loglog(*zip(*pts, strict=True), style, ms=4, label=names[scheme])
    if not ax.lines:
        ax.text(0.5, 0.5, "no finished run with a positive count and error",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
    ax.set_xlabel("transmissions in 60 s")
    ax.set_ylabel("steady-state position error (m)")
    ax.set_title(escape(title))
    if ax.lines:
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return fig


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


def save_all(results, directory: str | Path, name: str,
             events: bool | None = None) -> list[tuple[Path, str | None]]:
    """Write the figures of a run into ``directory``; never raises for a figure.

    ``results`` is ``{label: Result}`` (or one :class:`~etsmc.result.Result`); ``name`` goes into
    the titles only (file names are fixed: ``position.png``, ``errors.png``, ``sliding.png``,
    ``inputs.png``, ``estimation.png``, and with ``events`` ``intervals.png`` and
    ``events.png``). ``events=None`` draws the event figures when some run sent fewer samples
    than it logged. Returns ``[(path, None)]`` for a written figure and ``[(path, reason)]`` for
    a skipped one; a skipped figure's file left by an earlier run is removed so that the
    directory never shows a figure of another run.
    """
    directory = Path(directory)
    if isinstance(results, Result):
        results = {name: results}
    if events is None:
        events = any(len(r.event) and not np.all(r.event) for r in results.values())
    todo = RUN_FIGURES + (EVENT_FIGURES if events else ())
    out: list[tuple[Path, str | None]] = []
    for stem, fn, what in todo:
        path = directory / f"{stem}.png"
        before = set(plt.get_fignums())
        try:
            save(fn(results, f"{name}: {what}"), path)
        except ValueError as exc:
            out.append((path, str(exc)))
        except Exception as exc:  # a figure must not cost the run its other outputs
            out.append((path, f"{type(exc).__name__}: {exc}"))
        else:
            out.append((path, None))
            continue
        for num in set(plt.get_fignums()) - before:
            plt.close(num)
        path.unlink(missing_ok=True)
    return out
