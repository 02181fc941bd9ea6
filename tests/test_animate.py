"""etsmc animate: a short GIF with the expected frames, bad input refused in one line."""

import numpy as np
import pytest
from PIL import Image

from etsmc.animate import AnimateError, animate, frame_indices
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
        assert img.size == (11 * 40, 5 * 40)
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
