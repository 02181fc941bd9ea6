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
    insets = [sub for ax in fig.axes for sub in ax.child_axes]
    assert len(fig.axes) == 2 and len(insets) == 2  # two panels, one inset each
    lo, hi = insets[0].get_xlim()
    assert 0.0 < lo < hi <= 10.0
    plots.plt.close(fig)
    fig = plots.figure_sliding({"p": synthetic(50)}, "0.5 s")  # 4 samples in the window
    assert not any(ax.child_axes for ax in fig.axes)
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
    legend = [t.get_text() for t in plots.figure_legend(fig).get_texts()]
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
        legend = plots.figure_legend(fig)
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
    assert all(h.get_alpha() is None for h in plots.figure_legend(fig).legend_handles)
    plots.plt.close(fig)


def test_gains_legend_lists_only_runs_with_gains():
    without = synthetic(500)
    without.r[:] = np.nan
    fig = plots.figure_gains({"proposed": synthetic(500), "fsmc_do1": without}, "t")
    legend = [t.get_text() for t in plots.figure_legend(fig).get_texts()]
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


# --------------------------------------------------------------------------- journal figures

def _all_figures(n: int = 1200) -> dict:
    """Every figure of a run and the article's own (Psi, trade-off), drawn now."""
    events = np.zeros(n, bool)
    events[::7] = True
    res = {"proposed_et": synthetic(n, events=events), "nath_et": synthetic(n, events=events)}
    figs = {fn.__name__: fn(res, "Figure 99. $x$ cost 5$") for fn in RUN_FIGURES}
    figs["figure_psi"] = plots.figure_psi()
    figs["figure_tradeoff"] = plots.figure_tradeoff(_sweep(), "trade-off", duration=60.0)
    return figs


def _sweep() -> list[dict]:
    """A trade-off sweep whose periodic points lie next to the proposed ones (as they do in
    Experiment 2): their labels would overlap if drawn at a fixed offset."""
    rows = []
    for i, d in enumerate(np.geomspace(0.002, 0.2, 11)):
        events = 7500 * (0.002 / d) ** 0.35
        rows.append({"scheme": "proposed_et", "threshold": d, "events": events,
                     "position_error": 0.4 * d ** 0.9, "status": "ok"})
        rows.append({"scheme": "periodic", "threshold": 60 / events, "events": events * 1.03,
                     "position_error": 0.4 * d ** 0.9 * (1.1 if i % 2 else 0.92), "status": "ok"})
        rows.append({"scheme": "nath_et", "threshold": d, "events": 1100 * (0.002 / d) ** 0.2,
                     "position_error": 0.02 + 0.5 * d, "status": "ok"})
    return rows


def test_figures_are_drawn_at_journal_widths_and_saved_at_that_size(tmp_path):
    figs = _all_figures()
    own = {name: fig.get_size_inches() for name, fig in figs.items()}
    for name, fig in figs.items():
        path = plots.save(fig, tmp_path / f"{name}.png", dpi=100)
        w, h = own[name]
        assert w in (plots.SINGLE_COLUMN, plots.DOUBLE_COLUMN), (name, w)  # old: 11.5 in
        # the file has the size drawn: no tight bounding box cropping or growing it
        assert mpimg.imread(path).shape[:2] == (round(h * 100), round(w * 100)), name
    for width, inches in (("single", plots.SINGLE_COLUMN), ("double", plots.DOUBLE_COLUMN)):
        with plots.output_options(width=width):
            figs = _all_figures(300)
        assert {float(f.get_figwidth()) for f in figs.values()} == {inches}, width
        for fig in figs.values():
            plots.plt.close(fig)
    with pytest.raises(ValueError, match="allowed: auto, single, double"):
        plots.check_width("wide")


def test_no_title_is_drawn_unless_asked(tmp_path):
    for name, fig in _all_figures().items():
        drawn = [t.get_text() for ax in fig.axes for t in (ax.title, ax._left_title,
                                                           ax._right_title)]
        assert not fig.get_suptitle() and not any(drawn), (name, drawn)  # old: axes titles
        assert fig.get_label(), name  # the title is kept for the metadata
        plots.plt.close(fig)
    with plots.output_options(titles=True):
        fig = plots.figure_errors({"proposed": synthetic(300)}, "Figure 6. errors")
    assert fig.get_suptitle() == "Figure 6. errors"
    plots.plt.close(fig)
    fig = plots.figure_psi()
    path = plots.save(fig, tmp_path / "psi.png")
    from PIL import Image

    with Image.open(path) as img:  # plain text: no mathtext in the metadata
        assert img.text["Title"] == "Figure 1. Transition function Ψ(x) (2.5), ξ = 0.5, \u03b1_3 = 1"
    # a figure made elsewhere with a suptitle: drawn only when asked, in the metadata always
    fig, ax = plots.plt.subplots(figsize=(3, 2))
    ax.plot([0, 1])
    fig.suptitle("made elsewhere")
    plots.save(fig, tmp_path / "elsewhere.png")
    with Image.open(tmp_path / "elsewhere.png") as img:
        assert img.text["Title"] == "made elsewhere"
    assert not fig.get_suptitle()


def test_pdf_fonts_are_truetype_and_svg_text_is_text(tmp_path):
    fig = plots.figure_errors({"proposed": synthetic(300)}, "Figure 6. $E$")
    plots.save(fig, tmp_path / "f.png", formats="pdf,svg")
    pdf = (tmp_path / "f.pdf").read_bytes()
    assert b"/FontFile2" in pdf and b"/Type3" not in pdf  # old: Type 3 fonts only
    svg = (tmp_path / "f.svg").read_text()
    assert "<text" in svg and "font-family" in svg  # old: every glyph a path


def _inset_boxes(fig):
    """``[(panel, inset box in display coordinates with its tick labels)]`` after drawing."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    return [(ax, sub.get_tightbbox(renderer)) for ax in fig.axes for sub in ax.child_axes]


def _crosses(ax, box) -> list[str]:
    from matplotlib.path import Path

    hits = []
    for line in ax.get_lines():
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy) > 1 and Path(xy).intersects_bbox(box, filled=False):
            hits.append(line.get_label())
    return hits


@pytest.mark.parametrize("fn", [plots.figure_inputs, plots.figure_sliding,
                                plots.figure_estimation_error])
def test_insets_cover_no_data_and_have_readable_text(fn):
    res = synthetic(3001)
    # an omega oscillating over its whole range at every time: no corner of that panel is free
    res.V[:, 1] = np.sin(2.0 * res.t)
    res.s[:, 1] = np.sin(1.3 * res.t) * np.exp(-0.02 * res.t)
    fig = fn({"proposed": res, "fc_do2": synthetic(3001)}, "t")
    boxes = _inset_boxes(fig)
    assert len(boxes) == 2
    for ax, box in boxes:
        assert not _crosses(ax, box), (fn.__name__, _crosses(ax, box))  # old: centre right
        sub = ax.child_axes[0]
        sizes = [t.get_fontsize() for t in sub.get_xticklabels() + sub.get_yticklabels()]
        assert min(sizes) >= plots.INSET_TEXT >= 7.0  # old: 6 pt
    plots.plt.close(fig)


def test_tradeoff_labels_overlap_nothing():
    fig = plots.figure_tradeoff(_sweep(), "t", duration=60.0,
                                article={"proposed_et": (362, 0.0177, "article")})
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    notes = [t for t in ax.texts if t.get_text().startswith(("$", "T"))]
    assert len(notes) >= 12  # most of the 18 chosen points found a place
    # the text's own box (an annotation's extent includes its leader line)
    boxes = [matplotlib.text.Text.get_window_extent(t, renderer) for t in notes]
    frame = ax.get_window_extent(renderer)
    for i, a in enumerate(boxes):
        assert frame.x0 <= a.x0 and a.x1 <= frame.x1 and frame.y0 <= a.y0 and a.y1 <= frame.y1
        assert not any(a.overlaps(b) for b in boxes[i + 1:]), notes[i].get_text()  # old: overlap
        assert not _crosses(ax, a), notes[i].get_text()
    plots.plt.close(fig)


def test_the_proposed_scheme_is_drawn_on_top_even_when_it_chatters():
    smooth, rough = synthetic(2000), synthetic(2000)
    rough.V[:, 0] = 1.0 + 0.5 * np.sign(np.sin(900 * rough.t))
    fig = plots.figure_inputs({"proposed": rough, "fc_do2": smooth, "fsmc_do1": rough}, "t")
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    prop = lines[plots.SCHEMES["proposed"].name]
    others = [lines[plots.SCHEMES[k].name] for k in ("fc_do2", "fsmc_do1")]
    assert all(prop.get_zorder() > o.get_zorder() for o in others)  # old: under both
    assert prop.get_alpha() is None and prop.get_linewidth() >= 1.0  # old: faint
    assert others[1].get_alpha() is not None  # FSMC's chattering is still drawn faint
    plots.plt.close(fig)
    fig = plots.figure_position({"proposed": synthetic(500), "nath_et": synthetic(500)}, "t")
    z = {line.get_color(): line.get_zorder() for line in fig.axes[0].get_lines()
         if line.get_linestyle() == "-"}
    assert z[plots.SCHEMES["proposed"].color] > z[plots.SCHEMES["nath_et"].color]
    plots.plt.close(fig)


def test_applied_command_is_drawn_dashed_where_it_differs():
    res = synthetic(1000)
    res.V_applied = res.V.copy()
    res.V_applied[:200, 0] = 0.5  # a limit during the first 2 s
    fig = plots.figure_inputs({"proposed": res}, "t")
    texts = [t.get_text() for t in plots.figure_legend(fig).get_texts()]
    assert texts == [plots.SCHEMES["proposed"].name, f"{plots.SCHEMES['proposed'].name}, applied"]
    dashed = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() != "-"]
    assert len(dashed) == 1 and dashed[0].get_ydata()[0] == 0.5
    plots.plt.close(fig)


def test_plain_text_of_mathtext():
    from etsmc.layout import plain

    assert plain(r"Figure 1. Transition function $\Psi(x)$ (2.5)") == \
        "Figure 1. Transition function Ψ(x) (2.5)"
    assert plain(r"$d_1 - \hat{d}_1$ (m/s)") == "d_1 - d̂_1 (m/s)"
    assert plain(r"$t_{k+1} - t_k$ (s)") == "t_(k+1) - t_k (s)"
    assert plain(r"$\max\,\sqrt{E_x^2 + E_y^2}$") == "max √(E_x^2 + E_y^2)"
    assert plain(r"cost 5\$ and \$x\$") == "cost 5$ and $x$"  # escaped: drawn literally
    assert plain("a\nb") == "a; b" and plain("one $ dollar") == "one $ dollar"



def test_pareto_front_figure_labels_its_points_and_marks_the_article(tmp_path):
    from etsmc.tuning import results as R
    from etsmc.tuning.spec import parse_tune

    spec = parse_tune({"param": [{"key": "trigger.delta", "low": 0.001, "high": 0.1}],
                       "objective": [{"metric": "transmissions"},
                                     {"metric": "position_error", "stat": "max"}]}, "t")
    rng = np.random.default_rng(3)
    rows = []
    for n in range(60):
        x = float(10 ** rng.uniform(2.5, 4.5))
        rows.append({"number": n, "state": "COMPLETE", "trigger.delta": 0.01,
                     "mean_transmissions": x, "max_position_error": float(3.0 / x * 10 **
                                                                         rng.uniform(0, 1.5)),
                     "feasible": bool(n % 3)})
    front = R.pareto(rows, spec)
    reference = {name: {"params": {"trigger.delta": 0.02}, "values": [2359.0, 0.0159],
                        "margins": {"limit.max_max_theta": 0.09}, "summary": {}}
                 for name in ("article", "defaults")}
    from etsmc import plots

    with plots.plt.rc_context(plots.RC):
        fig = R._front(plots, rows, front, spec, reference, "tune: front")
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert {str(r["number"]) for r in front} <= set(texts)  # old: no point labelled
    assert "article = defaults" in texts  # one mark for the two equal reference points
    legend = [t.get_text() for t in plots.figure_legend(fig).get_texts()]
    assert "article = defaults (infeasible)" in legend
    assert ax.get_xlabel() == "transmissions, mean over the set"
    assert ax.get_ylabel() == "steady-state position error, max over the set (m)"
    assert fig.get_figwidth() == plots.DOUBLE_COLUMN and not fig.get_suptitle()
    fig.canvas.draw()
    boxes = [matplotlib.text.Text.get_window_extent(t) for t in ax.texts]
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    plots.plt.close(fig)
    R.front_figure(tmp_path / "front.png", rows, front, spec, reference, "tune: front")
    assert mpimg.imread(tmp_path / "front.png").shape[1] == plots.DOUBLE_COLUMN * plots.DEFAULT_DPI


def test_cli_titles_and_width(tmp_path):
    from helpers import cli
    from PIL import Image

    scenario = tmp_path / "short.toml"
    assert cli("scenarios", "--copy", "exp1_case1", scenario).returncode == 0
    scenario.write_text(scenario.read_text().replace("duration = 60.0", "duration = 2.0"))
    out = tmp_path / "out"
    p = cli("run", scenario, "--out", out, "--width", "single", "--titles", "--dpi", "100")
    assert p.returncode == 0, p.stderr
    with Image.open(out / "errors.png") as img:  # the errors figure is double column by itself
        assert img.size[0] == 350 and img.text["Title"] == "short: posture error"  # the copy is named after its file
    p = cli("run", scenario, "--out", out, "--width", "wide")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert "allowed: auto, single, double" in p.stderr
