"""Every figure draws any run: short, long, diverged, event-triggered, oddly named."""

import resource
import time

import matplotlib
import matplotlib.image as mpimg
import numpy as np
import pytest

from etsmc import plots
from etsmc.result import STATUS_DIVERGED, Result

RUN_FIGURES = [plots.figure_position, plots.figure_errors, plots.figure_sliding,
               plots.figure_inputs, plots.figure_estimation_error, plots.figure_gains,
               plots.figure_intervals, plots.figure_event_count]
ODD_NAMES = ["$x_1$ cost 5$", "_hidden", "under_score_{k}", "a\nb\tc\x00", "\\frac{1}{2} %&#^",
             "é ü 中文", "x" * 5000, "$"]
TIME_BUDGET = 20.0
"""Seconds per figure on a shared 2-core machine (they take about 1 s)."""
RSS_BUDGET_MB = 500
"""Growth of the peak resident set over a test (the original failure reached 24 GB)."""


def synthetic(n: int, dt: float = 0.01, events=None, status: str = "ok") -> Result:
    """A tracking-like run: decaying errors, a chattering command, a noisy estimate."""
    t = np.arange(n) * dt
    rng = np.random.default_rng(1)
    E = np.column_stack([np.exp(-t), 0.5 * np.exp(-t) * np.cos(t), 0.1 * np.exp(-2 * t)])
    q_ref = np.column_stack([np.cos(0.1 * t), np.sin(0.1 * t), 0.1 * t])
    V = np.column_stack([1.0 + 0.01 * np.sign(np.sin(300 * t)), 0.1 + 0.001 * np.cos(t)])
    event = np.ones(n, bool) if events is None else np.asarray(events, bool)
    return Result(t=t, q=q_ref + E, q_ref=q_ref, E=E, V=V, s=E[:, :2].copy(),
                  d=np.column_stack([np.sin(t), np.cos(t)]),
                  d_hat=np.column_stack([np.sin(t), np.cos(t)]) + 1e-3 * rng.standard_normal((n, 2)),
                  r=np.ones((n, 2)), event=event, lost=np.zeros(n, bool), dt=dt, status=status)


def diverged(kind: str) -> Result:
    res = synthetic(1500, status=STATUS_DIVERGED)
    for name in ("q", "E", "V", "s", "d_hat", "r"):
        arr = getattr(res, name)
        if kind == "huge":
            arr[1000:] = np.geomspace(1.0, 1e300, 500)[:, None]
            arr[1400:] *= -1.0
        elif kind == "inf":
            arr[1200:] = np.inf
            arr[1300:] = -np.inf
        elif kind == "nan":
            arr[1000:] = np.nan
        else:  # mixed
            arr[900:1000] = 1e300
            arr[1000:1200] = np.inf
            arr[1200:] = np.nan
    return res


def _max_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def _check_png(path) -> None:
    assert path.stat().st_size > 0
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 50 and img.shape[1] > 50
    # a figure larger than MAX_INCHES at the dpi would mean an unbounded bounding box
    assert max(img.shape[:2]) <= plots.MAX_INCHES * plots.DEFAULT_DPI + 50


def _draw_all(results: dict, tmp_path, title: str = "run") -> None:
    rss0 = _max_rss_mb()
    for fn in RUN_FIGURES:
        t0 = time.perf_counter()
        path = plots.save(fn(results, f"{title}: {fn.__name__}"), tmp_path / f"{fn.__name__}.png")
        assert time.perf_counter() - t0 < TIME_BUDGET, fn.__name__
        _check_png(path)
    assert _max_rss_mb() - rss0 < RSS_BUDGET_MB
    assert plots.plt.get_fignums() == []


# --------------------------------------------------------------------------- lengths

SLOW = pytest.mark.slow  # the long tier: the same drawing on more inputs


@pytest.mark.parametrize(("n", "dt"), [(2, 0.01), pytest.param(3, 0.5, marks=SLOW),
                                       pytest.param(101, 0.01, marks=SLOW),
                                       pytest.param(1001, 0.01, marks=SLOW), (6001, 0.01)])
def test_every_figure_draws_runs_of_any_length(tmp_path, n, dt):
    _draw_all({"proposed": synthetic(n, dt)}, tmp_path)


def test_long_run_600_s_at_1_ms(tmp_path):
    res = synthetic(600_001, dt=0.001)
    rng = np.random.default_rng(0)
    res.event = rng.random(len(res.t)) < 0.05
    res.event[0] = True
    t0 = time.perf_counter()
    _draw_all({"proposed": res, "other": synthetic(600_001, dt=0.001)}, tmp_path)
    assert time.perf_counter() - t0 < 8 * TIME_BUDGET


def test_zoom_window_follows_the_run():
    assert plots.zoom_window(60.0, *plots.SLIDING_ZOOM) == pytest.approx((40.0, 45.0))
    assert plots.zoom_window(60.0, *plots.INPUT_ZOOM) == pytest.approx((40.0, 42.0))
    lo, hi = plots.zoom_window(10.0, *plots.SLIDING_ZOOM)
    assert 6.0 < lo < hi <= 10.0
    lo, hi = plots.zoom_window(600.0, *plots.INPUT_ZOOM)
    assert lo == pytest.approx(400.0) and hi - lo == pytest.approx(2.0)


def test_inset_inside_short_runs_and_none_when_too_short():
    fig = plots.figure_sliding({"p": synthetic(1001)}, "10 s")
    assert len(fig.axes) == 4  # two panels, one inset each
    lo, hi = fig.axes[2].get_xlim()
    assert 0.0 < lo < hi <= 10.0
    plots.plt.close(fig)
    fig = plots.figure_sliding({"p": synthetic(50)}, "0.5 s")  # 4 samples in the window
    assert len(fig.axes) == 2
    plots.plt.close(fig)


# --------------------------------------------------------------------------- diverged

@pytest.mark.parametrize("kind", [pytest.param("huge", marks=SLOW), "inf",
                                  pytest.param("nan", marks=SLOW), "mixed"])
def test_diverged_runs_draw_with_bounded_memory(tmp_path, kind):
    _draw_all({"proposed": diverged(kind), "fine": synthetic(1500)}, tmp_path)


def test_drawable_and_notes():
    y, bad, clipped = plots.drawable(np.array([1.0, np.inf, -np.inf, np.nan, 1e300, -1e40]))
    assert bad == 3 and clipped == 2
    assert np.isnan(y[1:4]).all() and y[4] == plots.CLIP and y[5] == -plots.CLIP
    fig = plots.figure_errors({"p": diverged("mixed")}, "t")
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert any("non-finite" in t for t in texts) and any("drawn at the limit" in t for t in texts)
    plots.plt.close(fig)


def test_nothing_finite_raises_a_clear_error():
    res = synthetic(100)
    res.E[:] = np.nan
    with pytest.raises(ValueError, match="no finite value of E"):
        plots.figure_errors({"p": res}, "t")
    with pytest.raises(ValueError, match="no result"):
        plots.figure_errors({}, "t")
    empty = synthetic(0)
    with pytest.raises(ValueError, match="logged no sample"):
        plots.figure_sliding({"p": empty}, "t")
    assert plots.plt.get_fignums() == []


# --------------------------------------------------------------------------- decimation

def test_decimation_keeps_peaks_and_gaps():
    n = 600_001
    y = np.zeros(n)
    y[123_457] = 5.0
    y[400_001] = -3.0
    y[500_000:500_010] = np.nan
    idx = plots.decimate(y)
    assert len(idx) <= 2 * plots.MAX_POINTS + 2
    assert idx[0] == 0 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)
    assert np.nanmax(y[idx]) == 5.0 and np.nanmin(y[idx]) == -3.0 and np.isnan(y[idx]).any()
    assert len(plots.decimate(np.zeros(100))) == 100


# --------------------------------------------------------------------------- events

def test_event_triggered_runs(tmp_path):
    few = np.zeros(3000, bool)
    few[[0, 10, 700, 2999]] = True
    only_first = np.zeros(3000, bool)
    only_first[0] = True
    none = np.zeros(3000, bool)
    _draw_all({"few": synthetic(3000, events=few), "first only": synthetic(3000, events=only_first),
               "none": synthetic(3000, events=none)}, tmp_path)
    fig = plots.figure_intervals({"first only": synthetic(3000, events=only_first)}, "t")
    assert fig.axes[0].get_yscale() == "linear"
    assert "no event after the first" in fig.axes[0].texts[0].get_text()
    plots.plt.close(fig)


# --------------------------------------------------------------------------- names

@pytest.mark.parametrize("name", [n if i < 2 else pytest.param(n, marks=SLOW)
                                  for i, n in enumerate(ODD_NAMES)])
def test_odd_names_are_drawn_literally(tmp_path, name):
    _draw_all({name: synthetic(200)}, tmp_path, title=name)


def test_escape():
    assert plots.escape("cost 5$ and $x$") == r"cost 5\$ and \$x\$"
    assert plots.escape("a\nb") == "a?b"
    assert len(plots.escape("x" * 1000)) == plots.TEXT_CHARS
    fig = plots.figure_errors({"_p": synthetic(20)}, "$a$")
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == [" _p"]
    plots.plt.close(fig)


# --------------------------------------------------------------------------- save_all

def test_save_all_writes_or_reports_every_figure(tmp_path):
    out = plots.save_all({"proposed": synthetic(500)}, tmp_path, "$weird_name$")
    assert [p.name for p, _ in out] == ["position.png", "errors.png", "sliding.png",
                                        "inputs.png", "estimation.png"]
    assert all(reason is None for _, reason in out)
    for path, _ in out:
        _check_png(path)
    events = np.zeros(500, bool)
    events[::7] = True
    out = plots.save_all(synthetic(500, events=events), tmp_path / "et", "et")
    assert [p.name for p, _ in out][-2:] == ["intervals.png", "events.png"]


def test_save_all_skips_with_a_reason_and_removes_stale_files(tmp_path):
    plots.save_all({"p": synthetic(500)}, tmp_path, "first")
    bad = synthetic(500)
    bad.s[:] = np.nan
    out = dict(plots.save_all({"p": bad}, tmp_path, "second"))
    assert out[tmp_path / "sliding.png"] == "no finite value of s to draw"
    assert not (tmp_path / "sliding.png").exists()
    assert out[tmp_path / "errors.png"] is None and (tmp_path / "errors.png").exists()
    assert plots.plt.get_fignums() == []


def test_save_ignores_an_unbounded_tight_box(tmp_path):
    fig, ax = plots.plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1])
    ax.text(0.5, 1e3, "far away", transform=ax.transAxes)  # would make a 3e5-pixel image
    rss0 = _max_rss_mb()
    path = plots.save(fig, tmp_path / "far.png")
    _check_png(path)
    # the figure's own 4 x 3 in at the default dpi
    assert mpimg.imread(path).shape[:2] == (3 * plots.DEFAULT_DPI, 4 * plots.DEFAULT_DPI)
    assert _max_rss_mb() - rss0 < RSS_BUDGET_MB


# --------------------------------------------------------------------------- style

def _axis_texts(fig) -> list[str]:
    return [t for ax in fig.axes for t in (ax.get_xlabel(), ax.get_ylabel()) if t]


def test_every_axis_has_mathematics_and_units():
    events = np.zeros(1000, bool)
    events[::9] = True
    res = {"proposed_et": synthetic(1000, events=events), "nath_et": synthetic(1000)}
    for fn in RUN_FIGURES:
        fig = fn(res, "t")
        labels = _axis_texts(fig)
        assert labels, fn.__name__
        for text in labels:
            assert "(" in text and text.endswith(")"), (fn.__name__, text)  # a unit
            assert "_" not in text.replace("$", "").split("(")[0] or "$" in text, text
        for code in ("t_{k+1}", "d_hat", "E_theta", "omega (", "dPsi"):
            assert not any(code in t and "$" not in t for t in labels), (fn.__name__, labels)
        plots.plt.close(fig)


def test_errors_figure_has_a_logarithmic_panel_showing_the_steady_state():
    res = synthetic(6001)  # E_x decays to exp(-60) ~ 1e-26: invisible on a linear axis
    fig = plots.figure_errors({"proposed": res}, "t")
    logs = [ax for ax in fig.axes if ax.get_yscale() == "log"]
    assert len(logs) == 3
    assert logs[0].get_ylabel() == "$|E_x|$ (m)"
    lo, hi = logs[0].get_ylim()
    assert lo < 1e-10 and hi >= 0.9  # the transient and the steady state on the same panel
    plots.plt.close(fig)


def test_schemes_keep_name_and_colour_in_every_figure():
    events = np.zeros(600, bool)
    events[::5] = True
    res = {"nath_et": synthetic(600, events=events), "proposed_et": synthetic(600, events=events)}
    want = {plots.SCHEMES[k].name: plots.SCHEMES[k].color for k in res}
    for fn in (plots.figure_position, plots.figure_errors, plots.figure_inputs,
               plots.figure_event_count, plots.figure_intervals):
        fig = fn(res, "t")
        legend = fig.axes[0].get_legend()
        for text, handle in zip(legend.get_texts(), legend.legend_handles, strict=True):
            name = text.get_text().split(":")[0]
            if name in want:
                assert matplotlib.colors.same_color(handle.get_color(), want[name]), name
        assert {t.get_text().split(":")[0] for t in legend.get_texts()} >= set(want)
        plots.plt.close(fig)
    # older spellings name the same scheme
    assert plots.scheme_of("Nath et al. (reconstruction)") is plots.SCHEMES["nath_et"]
    assert plots.scheme_of("FSMC+Do1") is plots.SCHEMES["fsmc_do1"]
    assert plots.scheme_of("something else") is None


def test_chattering_is_drawn_under_and_faint():
    smooth, rough = synthetic(2000), synthetic(2000)
    rough.V[:, 0] = 1.0 + 0.5 * np.sign(np.sin(900 * rough.t))
    fig = plots.figure_inputs({"fsmc_do1": rough, "proposed": smooth}, "t")
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    fsmc, prop = lines[plots.SCHEMES["fsmc_do1"].name], lines[plots.SCHEMES["proposed"].name]
    assert fsmc.get_zorder() < prop.get_zorder()
    assert fsmc.get_alpha() is not None and fsmc.get_alpha() < 1.0 and prop.get_alpha() is None
    # the legend shows each scheme in its own style, not as one panel happened to draw it
    assert all(h.get_alpha() is None for h in fig.axes[0].get_legend().legend_handles)
    plots.plt.close(fig)


def test_gains_legend_lists_only_runs_with_gains():
    without = synthetic(500)
    without.r[:] = np.nan
    fig = plots.figure_gains({"proposed": synthetic(500), "fsmc_do1": without}, "t")
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == [plots.SCHEMES["proposed"].name]
    assert any("not drawn" in t.get_text() and "FSMC" in t.get_text() for t in fig.axes[-1].texts)
    plots.plt.close(fig)
    with pytest.raises(ValueError, match="no run has adaptive gains"):
        plots.figure_gains({"fsmc_do1": without}, "t")


def test_tradeoff_labels_thresholds_and_marks_the_article_point():
    rows = [{"scheme": "proposed_et", "threshold": d, "events": 3000 / d ** 0.3,
             "position_error": d / 10, "status": "ok"} for d in (0.005, 0.01, 0.02)]
    rows += [{"scheme": "periodic", "threshold": p, "events": 60 / p, "position_error": p,
              "status": "ok"} for p in (0.01, 0.05)]
    fig = plots.figure_tradeoff(rows, "t", article={"proposed_et": (362, 0.0177, "article")},
                                duration=60.0)
    ax = fig.axes[0]
    notes = [t.get_text() for t in ax.texts]
    assert r"$\delta$=0.02" in notes and "$T$=0.05" in notes
    stars = [line for line in ax.get_lines() if line.get_marker() == "*"]
    assert len(stars) == 1 and stars[0].get_xdata()[0] == 362
    assert ax.get_xlabel() == "transmissions in 60 s (count)"
    plots.plt.close(fig)


# --------------------------------------------------------------------------- formats

def test_save_writes_each_format_at_the_dpi(tmp_path):
    fig = plots.figure_errors({"proposed": synthetic(300)}, "Figure 6. errors")
    first = plots.save(fig, tmp_path / "f.png", formats="png,pdf,svg", dpi=72)
    assert first == tmp_path / "f.png"
    assert (tmp_path / "f.pdf").read_bytes().startswith(b"%PDF")
    svg = (tmp_path / "f.svg").read_text()
    assert "<svg" in svg and "Figure 6. errors" in svg
    from PIL import Image

    with Image.open(tmp_path / "f.png") as img:
        assert img.text.get("Title") == "Figure 6. errors"
        small = img.size
    plots.save(plots.figure_errors({"proposed": synthetic(300)}, "t"), tmp_path / "g.png", dpi=144)
    with Image.open(tmp_path / "g.png") as img:
        assert img.size[0] == pytest.approx(2 * small[0], rel=0.05)


def test_output_options_and_bad_formats(tmp_path):
    with plots.output_options(formats=["svg"], dpi=50):
        out = plots.save_all({"proposed": synthetic(300)}, tmp_path, "run")
    assert {p.suffix for p, _ in out} == {".svg"} and all(r is None for _, r in out)
    assert not list(tmp_path.glob("*.png"))
    assert plots.current_formats() == ("png",)
    with pytest.raises(ValueError, match="allowed: png, pdf, svg"):
        plots.parse_formats("png,jpeg")
    with pytest.raises(ValueError, match="dpi"):
        plots.check_dpi(0)


@pytest.mark.parametrize("kind", ["short", pytest.param("long", marks=SLOW),
                                  pytest.param("diverged", marks=SLOW), "event"])
def test_every_figure_in_every_format(tmp_path, kind):
    events = np.zeros(3000, bool)
    events[::13] = True
    res = {"short": synthetic(3), "long": synthetic(60_001, dt=0.001),
           "diverged": diverged("mixed"), "event": synthetic(3000, events=events)}[kind]
    out = plots.save_all({"proposed_et": res, "nath_et": synthetic(len(res.t), res.dt)},
                         tmp_path, kind, events=True, formats=plots.FORMATS)
    assert all(reason is None for _, reason in out), out
    assert len(out) == 7 * len(plots.FORMATS)
    for path, _ in out:
        assert path.stat().st_size > 500
