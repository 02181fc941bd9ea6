"""Animation of a run: the robot moving along its reference, beside its error and command.

Frames of :data:`SIZE_PX` (1280 x 720 pixels at the default ``dpi``), text of 10-12 pt
(:data:`RC`). Left, the plane: the reference path (dashed), the reference point (cross), the
robot as a body pointing along its heading, the trail of its last ``trail`` seconds, and the
link: at every frame in which a sample was sent to the actuator (an event of the trigger), the
link from the reference point to the robot and the robot's outline flash, and the transmission
count grows. Right, drawn as time advances on axes fitted to the whole run: the magnitude of the
posture errors ``|E_x|, |E_y|, |E_theta|`` on a logarithmic axis (the 1 m transient and the
1e-3 m steady state both visible), and the command ``v`` and ``omega``, commanded (solid) and,
where the actuator applied another (limits, faults), applied (dashed), with the event instants
as ticks.

Written with :class:`matplotlib.animation.FuncAnimation`: GIF through Pillow (a dependency of
matplotlib), MP4 through ffmpeg (an ``ffmpeg`` on the ``PATH``, or the binary of the
``imageio-ffmpeg`` package: ``pip install 'etsmc[animate]'``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist

from etsmc import arguments, plots
from etsmc.plots import plt
from etsmc.result import Result, check_arrays

SUFFIXES = (".gif", ".mp4")
BODY = np.array([[1.0, 0.0], [0.3, 0.6], [-0.7, 0.6], [-0.7, -0.6], [0.3, -0.6]])
"""Outline of the robot in its own frame (front at +x), in units of its size."""
FLASH = "#D55E00"
MAX_POINTS = 1200
"""Most points of a curve drawn per frame (min/max decimation, :func:`etsmc.plots.decimate`)."""
TRAIL_POINTS = 300
"""Points of the trail drawn per frame."""
LIMITS = {"speed": (1e-3, 1e4), "fps": (1.0, 120.0), "trail": (0.0, 1e6), "dpi": (20.0, 600.0)}
"""Allowed range of each number of :func:`animate` (inclusive)."""
SIZE_PX = (1280, 720)
"""Frame size at :data:`DEFAULT_DPI` (pixels); another ``dpi`` scales it."""
DEFAULT_DPI = 100.0
"""Pixels per inch of the frames unless told otherwise."""
SIZE_IN = (SIZE_PX[0] / DEFAULT_DPI, SIZE_PX[1] / DEFAULT_DPI)
"""Frame size (in): 12.8 x 7.2."""
RC = {"font.size": 12.0, "axes.labelsize": 12.0, "axes.titlesize": 12.0,
      "xtick.labelsize": 10.5, "ytick.labelsize": 10.5, "legend.fontsize": 10.5,
      "axes.linewidth": 0.8, "lines.linewidth": 1.5, "figure.constrained_layout.h_pad": 0.06,
      "figure.constrained_layout.w_pad": 0.08}
"""matplotlib settings of the frames: text readable in a 1280 x 720 video."""
LOG_DECADES = 9.0
"""Most decades the error axis spans below the run's largest error."""


class AnimateError(ValueError):
    """A bad output name, speed or frame rate, a run with nothing to show, or no MP4 encoder."""


def ffmpeg_path() -> tuple[str, str] | None:
    """``(path, where)`` of an ffmpeg binary (on the ``PATH``, else imageio-ffmpeg's), or
    ``None``."""
    found = shutil.which("ffmpeg")
    if found:
        return found, "ffmpeg on the PATH"
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe(), "imageio-ffmpeg"
    except (ImportError, RuntimeError):
        return None


def frame_indices(t: np.ndarray, speed: float, fps: float) -> np.ndarray:
    """Sample index shown by each frame: frames ``1/fps`` s apart show instants ``speed/fps``
    s apart of the run, from its first to its last instant (both included)."""
    span = float(t[-1] - t[0])
    n = int(np.floor(span * fps / speed + 1e-9)) + 1
    times = t[0] + np.arange(n) * speed / fps
    idx = np.searchsorted(t, times, side="right") - 1
    idx = np.clip(idx, 0, len(t) - 1)
    if idx[-1] != len(t) - 1:
        idx = np.append(idx, len(t) - 1)
    return idx


def _finite_rows(res: Result) -> int:
    """Number of leading samples whose pose is finite (a diverged run stops there)."""
    bad = ~np.isfinite(res.q).all(axis=1) | ~np.isfinite(res.q_ref).all(axis=1)
    return int(np.argmax(bad)) if bad.any() else len(res.t)


def animate(result: Result, out: str | Path, speed: float = 4.0, fps: float = 15.0,
            trail: float = 5.0, dpi: float = DEFAULT_DPI, title: str = "") -> dict:
    """Write an animation of ``result`` to ``out`` (``.gif`` or ``.mp4``); return
    ``{"path", "frames", "fps", "speed", "writer"}``.

    ``speed`` is the speed-up over real time (1: real time), ``fps`` the frames per second of
    the file, ``trail`` the seconds of path drawn behind the robot, ``dpi`` the pixels per inch
    of the :data:`SIZE_IN` frames (:data:`DEFAULT_DPI`: 1280 x 720).

    Every argument is checked first (:class:`AnimateError`, one line naming it): ``result`` a
    :class:`~etsmc.result.Result` whose arrays have the shapes of a run
    (:func:`etsmc.result.check_arrays`), ``out`` a path ending in ``.gif`` or ``.mp4``, the
    numbers finite and within :data:`LIMITS`, ``title`` a string.
    """
    if not isinstance(result, Result):
        raise AnimateError(f"result: expected an etsmc.result.Result, got {arguments.show(result)}"
                           " (read a saved run with etsmc.result.load_result)")
    if not isinstance(out, (str, os.PathLike)):
        raise AnimateError(f"out: expected a path ending in .gif or .mp4, got "
                           f"{arguments.show(out)}")
    out = Path(out)
    if out.suffix.lower() not in SUFFIXES:
        raise AnimateError(f"{out}: suffix {out.suffix or '(none)'!r} not supported; allowed: "
                           f"{', '.join(SUFFIXES)}")
    if not isinstance(title, str):
        raise AnimateError(f"title: expected a string, got {arguments.show(title)}")
    values = {"speed": speed, "fps": fps, "trail": trail, "dpi": dpi}
    try:
        speed, fps, trail, dpi = (arguments.number(values[name], name, ge=lo, le=hi)
                                  for name, (lo, hi) in LIMITS.items())
        dt = arguments.number(result.dt, "result", key="dt", gt=0.0, unit="s")
        check_arrays(result.arrays(), dt, "result")
    except ValueError as exc:
        raise AnimateError(str(exc)) from None
    n = _finite_rows(result)
    if n < 2:
        raise AnimateError("the run has fewer than two samples with a finite pose: nothing to "
                           "animate")
    from matplotlib import animation

    if out.suffix.lower() == ".gif":
        writer, how = animation.PillowWriter(fps=fps), "Pillow (GIF)"
    else:
        found = ffmpeg_path()
        if found is None:
            raise AnimateError("MP4 needs ffmpeg: pip install 'etsmc[animate]' (imageio-ffmpeg) "
                               "or install ffmpeg, or write a .gif")
        plt.rcParams["animation.ffmpeg_path"] = found[0]
        writer, how = animation.FFMpegWriter(fps=fps, codec="libx264",
                                             extra_args=["-pix_fmt", "yuv420p"]), \
            f"ffmpeg ({found[1]})"
    t = result.t[:n]
    frames = frame_indices(t, speed, fps)
    with plt.rc_context(RC):
        fig, update, moving = _scene(result, n, trail, title)
        fig.set_dpi(dpi)
        _freeze_background(fig, moving)
        anim = animation.FuncAnimation(fig, update, frames=frames, blit=False, repeat=False)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.stem}.partial{out.suffix}")
        try:
            anim.save(tmp, writer=writer, dpi=fig.dpi)
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
            plt.close(fig)
    return {"path": out, "frames": len(frames), "fps": fps, "speed": speed, "writer": how}


def _fitted(ax, *columns: np.ndarray, below: float = 0.05) -> None:
    """``ax``'s y limits fitted to the finite values of ``columns``: 5 % margin above, ``below``
    of the span below."""
    values = np.concatenate([np.asarray(c, dtype=float).ravel() for c in columns])
    values = values[np.isfinite(values)]
    lo, hi = (float(values.min()), float(values.max())) if values.size else (-1.0, 1.0)
    lo, hi = max(lo, -plots.CLIP), min(hi, plots.CLIP)
    span = hi - lo if hi > lo else max(abs(hi), 1e-2)
    ax.set_ylim(lo - below * span, hi + 0.05 * span)


def _fitted_log(ax, mags: np.ndarray) -> None:
    """``ax``'s logarithmic y limits fitted to the positive finite values of ``mags``, at most
    :data:`LOG_DECADES` below the largest."""
    good = mags[np.isfinite(mags) & (mags > 0)]
    hi = min(float(good.max()), plots.CLIP) if good.size else 1.0
    lo = max(float(good.min()) if good.size else hi * 1e-3, hi * 10.0 ** -LOG_DECADES,
             plots.LOG_FLOOR)
    ax.set_ylim(lo / 2.0, hi * 2.0) if hi > lo else ax.set_ylim(hi / 10.0, hi * 10.0)


def _scene(res: Result, n: int, trail: float, title: str):
    """The figure and its per-frame update function ``update(k)`` (``k``: sample index)."""
    t, q, qr = res.t[:n], res.q[:n], res.q_ref[:n]
    E = np.asarray(res.E[:n], dtype=float)
    mags = np.maximum(np.abs(E), plots.LOG_FLOOR)
    V = np.asarray(res.V[:n], dtype=float)
    Va = np.asarray(res.V_applied[:n], dtype=float)
    applied = plots._applied_differs(res)
    event = np.asarray(res.event[:n], dtype=bool) if len(res.event) >= n else np.ones(n, bool)
    sent = np.cumsum(event)
    fig = plt.figure(figsize=SIZE_IN, layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=[1.0, 1.15])
    ax = fig.add_subplot(grid[:, 0])
    ax_e = fig.add_subplot(grid[0, 1])
    ax_v = fig.add_subplot(grid[1, 1], sharex=ax_e)
    ax_w = fig.add_subplot(grid[2, 1], sharex=ax_e)
    color = plots.SCHEMES["proposed"].color
    pts = np.vstack([q[:, :2], qr[:, :2]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = 0.035 * float(max(hi - lo)) or 0.1
    pad = 3 * size
    # the whole run in view, the box filled (equal scales: the data limits grow to fit)
    ax.update_datalim([lo - pad, hi + pad])
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view(tight=True)
    path_idx = plots.decimate(qr[:, 0], qr[:, 1], max_points=MAX_POINTS)
    ax.plot(qr[path_idx, 0], qr[path_idx, 1], label="reference path", **plots.REFERENCE_STYLE)
    trail_line, = ax.plot([], [], color=color, lw=2.0, alpha=0.8, label=f"trail ({trail:g} s)")
    link, = ax.plot([], [], color=FLASH, lw=1.5, ls=":")
    ref_pt, = ax.plot([], [], "x", color="k", ms=10, mew=2.5, label="reference point")
    body = plt.Polygon(BODY * size, closed=True, fc=color, ec="k", lw=1.0, zorder=5,
                       label="robot (front: heading)")
    ax.add_patch(body)
    status = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", family="monospace")
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", framealpha=0.85)
    ax.set_title(plots.escape(title) if title else "robot and reference")
    names = [("$|E_x|$ (m)", "#0072B2"), ("$|E_y|$ (m)", "#009E73"),
             (r"$|E_\theta|$ (rad)", "#CC79A7")]
    e_lines = [ax_e.semilogy([], [], color=c, lw=1.2, label=lab)[0] for lab, c in names]
    ax_e.set_ylabel("posture error")
    _fitted_log(ax_e, mags)
    v_lines, a_lines = [], []
    for i, (a, label, c) in enumerate(((ax_v, "$v$ (m/s)", "#0072B2"),
                                      (ax_w, r"$\omega$ (rad/s)", "#E69F00"))):
        v_lines.append(a.plot([], [], color=c, lw=1.2, label="commanded")[0])
        if applied:
            a_lines.append(a.plot([], [], color="k", lw=1.2, ls="--", label="applied")[0])
            a.legend(loc="upper right", ncol=2, framealpha=0.85)
        # the omega panel keeps its lowest eighth free for the event ticks
        _fitted(a, V[:, i], Va[:, i] if applied else V[:, i], below=0.05 if i == 0 else 0.2)
        a.set_ylabel(label)
    ax_e.legend(loc="upper right", ncol=3, framealpha=0.85)
    for a in (ax_e, ax_v, ax_w):
        a.set_xlim(float(t[0]), float(t[-1]))
        a.grid(alpha=0.3, which="major")
    for a in (ax_e, ax_v):
        a.tick_params(labelbottom=False)
    ax_w.set_xlabel("$t$ (s)")
    ev_times = t[event]
    ticks, = ax_w.plot([], [], "|", color=FLASH, ms=8, mew=0.8, alpha=0.6,
                       transform=ax_w.get_xaxis_transform())
    idx = plots.decimate(*mags.T, *V.T, *(Va.T if applied else ()), max_points=MAX_POINTS)
    step = max(1, int(round(trail / max(float(np.median(np.diff(t))), 1e-12) / TRAIL_POINTS)))
    state = {"prev": 0}

    def update(k: int):
        prev = state["prev"] if state["prev"] <= k else 0
        state["prev"] = k
        x, y, th = (float(v) for v in q[k])
        c, s = np.cos(th), np.sin(th)
        body.set_xy(BODY * size @ np.array([[c, s], [-s, c]]) + [x, y])
        flash = bool(event[prev + 1:k + 1].any()) or (k == 0 and bool(event[0]))
        body.set_edgecolor(FLASH if flash else "k")
        body.set_linewidth(3.0 if flash else 1.0)
        link.set_data([qr[k, 0], x], [qr[k, 1], y] if flash else [])
        if not flash:
            link.set_data([], [])
        first = int(np.searchsorted(t, t[k] - trail))
        trail_line.set_data(np.append(q[first:k + 1:step, 0], x), np.append(q[first:k + 1:step, 1], y))
        ref_pt.set_data([qr[k, 0]], [qr[k, 1]])
        shown = idx[idx <= k]
        for i, line in enumerate(e_lines):
            line.set_data(t[shown], mags[shown, i])
        for i, line in enumerate(v_lines):
            line.set_data(t[shown], V[shown, i])
        for i, line in enumerate(a_lines):
            line.set_data(t[shown], Va[shown, i])
        past = ev_times[ev_times <= t[k]]
        ticks.set_data(past, np.full(len(past), 0.06))
        status.set_text(f"t = {t[k]:6.2f} s\ntransmissions {int(sent[k])}"
                        + ("\nsample sent" if flash else ""))
        status.set_color(FLASH if flash else "k")
        return moving

    moving = [body, link, trail_line, ref_pt, *e_lines, *v_lines, *a_lines, ticks, status]
    return fig, update, moving


def _freeze_background(fig, moving: list) -> None:
    """Draw everything that does not move (axes, ticks, labels, legends, the reference path)
    once into an image behind the figure and hide it, so that each frame draws only the moving
    artists: about ten times faster than drawing the whole figure per frame. The layout of
    that drawing is then kept (hiding the background's artists must not move the axes)."""
    for artist in moving:
        artist.set_visible(False)
    fig.canvas.draw()
    fig.set_layout_engine("none")
    background = np.asarray(fig.canvas.buffer_rgba()).copy()
    for artist in moving:
        artist.set_visible(True)
    for ax in fig.axes:
        ax.set_axis_off()
        legend = ax.get_legend()
        if legend is not None:
            legend.set_visible(False)
        for child in (*ax.lines, *ax.texts, *ax.collections, *ax.patches):
            if child not in moving:
                child.set_visible(False)
        ax.title.set_visible(False)
    fig.patch.set_visible(False)
    fig.add_artist(_Background(background[::-1].copy()))


class _Background(Artist):
    """A pre-rendered RGBA image of the whole figure, blitted as is (no resampling)."""

    def __init__(self, rgba: np.ndarray):
        super().__init__()
        self.rgba = rgba
        self.set_zorder(-10)

    def draw(self, renderer) -> None:
        gc = renderer.new_gc()
        renderer.draw_image(gc, 0, 0, self.rgba)
        gc.restore()
