"""etsmc animate: a short GIF with the expected frames, bad input refused in one line."""

import numpy as np
import pytest
from PIL import Image

from etsmc.animate import LOG_DECADES, RC, SIZE_PX, AnimateError, _scene, animate, frame_indices
from etsmc.result import Result


def _run(n=501, dt=0.01):
    t = np.arange(n) * dt
    qr = np.column_stack([np.cos(0.5 * t), np.sin(0.5 * t), 0.5 * t + np.pi / 2])
    E = np.column_stack([0.3 * np.exp(-t), 0.2 * np.exp(-t), 0.1 * np.exp(-t)])
    event = np.zeros(n, bool)
    event[::25] = True
    return Result(t=t, q=qr + E, q_ref=qr, E=E, V=np.column_stack([0.5 + E[:, 0], 0.5 + 0 * t]),
                  s=E[:, :2].copy(), d=np.zeros((n, 2)), d_hat=np.zeros((n, 2)),
                  r=np.ones((n, 2)), event=event, lost=np.zeros(n, bool), dt=dt)


def test_frames_follow_speed_and_rate():
    t = np.arange(1001) * 0.01  # 10 s
    assert len(frame_indices(t, 1.0, 10.0)) == 101  # real time: 10 frames per second of run
    idx = frame_indices(t, 5.0, 10.0)
    assert len(idx) == 21 and idx[0] == 0 and idx[-1] == 1000
    assert np.all(np.diff(idx) == 50)


def test_short_gif_has_its_frames_and_flashes(tmp_path):
    info = animate(_run(), tmp_path / "robot.gif", speed=1.0, fps=5.0, dpi=40, title="test")
    assert info["frames"] == 26 and info["writer"].startswith("Pillow")
    with Image.open(tmp_path / "robot.gif") as img:
        assert img.n_frames == 26
        assert img.size == (round(12.8 * 40), round(7.2 * 40))  # 1280 x 720 at 100 dpi
        img.seek(0)
        first = np.asarray(img.convert("RGB"), dtype=int)
        img.seek(img.n_frames - 1)
        last = np.asarray(img.convert("RGB"), dtype=int)
    assert np.abs(first - last).sum() > 0  # the robot moved
    assert not list(tmp_path.glob(".*partial*"))  # no temporary file left


def test_bad_input_is_one_clear_error(tmp_path):
    with pytest.raises(AnimateError, match=r"allowed: \.gif, \.mp4"):
        animate(_run(), tmp_path / "robot.avi")
    with pytest.raises(AnimateError, match=r"^speed: expected a finite number in \[0.001, 10000\], "
                                           r"got 0.0$"):
        animate(_run(), tmp_path / "robot.gif", speed=0)
    res = _run()
    res.q[:] = np.nan
    with pytest.raises(AnimateError, match="nothing to animate"):
        animate(res, tmp_path / "robot.gif")


@pytest.mark.parametrize("change, message", [
    ({"fps": "15"}, r"^fps: expected a finite number in \[1, 120\], got '15' \(a string\)$"),
    ({"dpi": float("nan")}, r"^dpi: expected a finite number in \[20, 600\], got nan$"),
    ({"trail": True}, r"^trail: expected .* got True \(a boolean\)$"),
    ({"title": 3}, r"^title: expected a string, got 3$"),
    ({"out": 3}, r"^out: expected a path ending in .gif or .mp4, got 3$"),
    ({"result": {"t": [0.0]}}, r"^result: expected an etsmc.result.Result, got "),
])
def test_every_argument_is_checked_in_one_line(tmp_path, change, message):
    args = {"result": _run(51), "out": tmp_path / "robot.gif", **change}
    with pytest.raises(AnimateError, match=message):
        animate(**args)
    assert not list(tmp_path.iterdir())


def test_a_result_with_inconsistent_arrays_is_refused_before_drawing(tmp_path):
    res = _run(51)
    res.E = res.E[:, :2]  # a hand-built result whose error lost a column
    with pytest.raises(AnimateError, match=r"^result: E must be shape \(51, 3\), got shape "
                                           r"\(51, 2\)$"):
        animate(res, tmp_path / "robot.gif")
    res = _run(51)
    res.event = res.event.astype(float)
    with pytest.raises(AnimateError, match=r"^result: event must be booleans"):
        animate(res, tmp_path / "robot.gif")
    res = _run(51)
    res.dt = -0.01
    with pytest.raises(AnimateError, match=r"^result: dt must be a finite number > 0"):
        animate(res, tmp_path / "robot.gif")


def test_default_frames_are_1280_by_720(tmp_path):
    info = animate(_run(21), tmp_path / "robot.gif", speed=10.0, fps=5.0)  # old: 880 x 400
    assert info["frames"] == 2
    with Image.open(tmp_path / "robot.gif") as img:
        assert img.size == SIZE_PX == (1280, 720)


def _axes(res):
    from etsmc.plots import plt

    with plt.rc_context(RC):
        fig, _, moving = _scene(res, len(res.t), 5.0, "t")
    plane, errors, v, omega = fig.axes
    return fig, plane, errors, v, omega, moving


def test_axes_are_fitted_to_the_run_and_text_is_readable():
    res = _run()
    fig, _, errors, v, omega, _ = _axes(res)
    assert errors.get_yscale() == "log"  # old: a linear +-max|E| axis
    lo, hi = errors.get_ylim()
    mags = np.abs(res.E)
    assert lo <= mags.min() and mags.max() <= hi <= 2.5 * mags.max()
    assert hi / lo < 10 ** (LOG_DECADES + 1)
    lo, hi = v.get_ylim()  # v = 0.5 + E_x in [0.5, 0.8]: old axis +-0.88
    assert 0.4 < lo < 0.5 and 0.8 < hi < 0.85
    lo, hi = omega.get_ylim()  # a constant 0.5 rad/s, with room below for the event ticks
    assert lo < 0.5 < hi and hi - lo < 1.0
    sizes = [t.get_fontsize() for ax in fig.axes for t in (ax.xaxis.label, ax.yaxis.label,
                                                            *ax.get_yticklabels())]
    assert min(sizes) >= 10.0  # old: 7-10 pt on a 11 x 5 in figure
    fig.clf()


def test_applied_command_is_drawn_beside_the_commanded_one():
    res = _run()
    res.V_applied = res.V.copy()
    res.V_applied[:100, 0] = 0.6  # a limit during the first second
    fig, _, _, v, omega, moving = _axes(res)
    for ax in (v, omega):
        styles = sorted(line.get_linestyle() for line in ax.get_lines() if line.get_label()
                        in ("commanded", "applied"))
        assert styles == ["-", "--"]  # old: the commanded command only
    assert sum(1 for a in moving if getattr(a, "get_label", lambda: "")() == "applied") == 2
    fig.clf()
    fig, _, _, v, _, _ = _axes(_run())  # nothing differs: no applied line, no legend
    assert [line.get_label() for line in v.get_lines()] == ["commanded"]
    assert v.get_legend() is None
    fig.clf()
