"""Figures as pure functions of results (matplotlib, Agg backend), numbered as in the article.

Every function takes ``{label: Result}`` so that the same figure holds one controller or several.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.axes_grid1.inset_locator import inset_axes, mark_inset

from etsmc.functions import pi_, psi, psi_coefficients
from etsmc.result import atomic_path

STYLE = {"linewidth": 1.2}


def save(fig, path: str | Path) -> Path:
    """Save ``fig`` as PNG atomically and close it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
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
    fig, ax = plt.subplots(figsize=(5, 5))
    first = next(iter(results.values()))
    ax.plot(first.q_ref[:, 0], first.q_ref[:, 1], "k--", label="reference", linewidth=1.0)
    for label, res in results.items():
        ax.plot(res.q[:, 0], res.q[:, 1], label=label, **STYLE)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _stacked(results: dict, key: str, labels: list[str], title: str, transform=None,
             zoom: tuple[float, float] | None = None):
    n = len(labels)
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.2 * n), sharex=True)
    n_res = len(results)
    for i, ax in enumerate(np.atleast_1d(axes)):
        ys = {label: (getattr(res, key)[:, i] if transform is None else transform(res)[:, i])
              for label, res in results.items()}
        for label, res in results.items():
            ax.plot(res.t, ys[label], label=label, zorder=_zorder(ys, label), **STYLE)
        ax.set_ylabel(labels[i])
        ax.grid(alpha=0.3)
        if zoom is not None:
            _inset(ax, results, key, i, zoom, transform)
    axes = np.atleast_1d(axes)
    axes[0].set_title(title, pad=22 if n_res > 1 else 6)
    axes[0].legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=n_res,
                   frameon=False)
    axes[-1].set_xlabel("t (s)")
    return fig


def _zorder(ys: dict, label: str) -> float:
    """Smoother curves on top: a chattering curve would otherwise hide the others."""
    tv = {k: float(np.nansum(np.abs(np.diff(v)))) for k, v in ys.items()}
    return 2.0 + sorted(tv.values(), reverse=True).index(tv[label])


def _inset(ax, results, key, i, window, transform):
    sub = inset_axes(ax, width="35%", height="45%", loc="center right", borderpad=1.0)
    lo, hi = np.inf, -np.inf
    ys = {label: (getattr(res, key)[:, i] if transform is None else transform(res)[:, i])
          for label, res in results.items()}
    for label, res in results.items():
        y = ys[label]
        m = (res.t >= window[0]) & (res.t <= window[1])
        sub.plot(res.t[m], y[m], linewidth=0.8, zorder=_zorder(ys, label))
        if np.any(m):
            lo, hi = min(lo, np.min(y[m])), max(hi, np.max(y[m]))
    if np.isfinite(lo):
        pad = 0.1 * (hi - lo) + 1e-12
        sub.set_ylim(lo - pad, hi + pad)
    sub.set_xlim(*window)
    sub.tick_params(labelsize=6)
    mark_inset(ax, sub, loc1=2, loc2=4, fc="none", ec="0.6")


def figure_errors(results: dict, title: str):
    """Posture errors ``E_x, E_y, E_theta`` (Figures 6, 7, 15)."""
    return _stacked(results, "E", ["E_x (m)", "E_y (m)", "E_theta (rad)"], title)


def figure_sliding(results: dict, title: str):
    """Sliding variables ``s_1, s_2`` (Figures 8, 9, 16)."""
    return _stacked(results, "s", ["s_1", "s_2"], title, zoom=(40.0, 45.0))


def figure_inputs(results: dict, title: str):
    """Control inputs ``v, omega`` with a zoomed inset of the steady state (Figures 10, 11, 17)."""
    return _stacked(results, "V", ["v (m/s)", "omega (rad/s)"], title, zoom=(40.0, 42.0))


def figure_estimation_error(results: dict, title: str):
    """Disturbance estimation errors ``d - d_hat`` (Figures 12, 13)."""
    return _stacked(results, "d", ["d_1 - d_hat_1", "d_2 - d_hat_2"], title,
                    transform=lambda r: r.d - r.d_hat, zoom=(40.0, 45.0))


def figure_gains(results: dict, title: str):
    """Adaptive gains ``r(t)`` of (3.23)."""
    return _stacked(results, "r", ["r_1", "r_2"], title)


def figure_intervals(results: dict, title: str):
    """Inter-event intervals against the event time (Figure 18)."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for label, res in results.items():
        times = res.t[res.event]
        ax.plot(times[1:], np.diff(times), ".", ms=2.5, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("t_{k+1} - t_k (s)")
    ax.set_yscale("log")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def figure_event_count(results: dict, title: str):
    """Cumulative number of events against time (Figure 19)."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for label, res in results.items():
        ax.step(res.t, np.cumsum(res.event), where="post", label=label, **STYLE)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("events")
    ax.set_title(title)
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
                     if r["scheme"] == scheme and r["status"] == "ok")
        if pts:
            ax.loglog(*zip(*pts, strict=True), style, ms=4, label=names[scheme])
    ax.set_xlabel("transmissions in 60 s")
    ax.set_ylabel("steady-state position error (m)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return fig
