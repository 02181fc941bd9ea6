"""The output commands: run with --format/--dpi and its index, export, animate."""

from helpers import cli as etsmc
from PIL import Image


def _short_scenario(tmp_path):
    """Experiment 2's scenario over 4 s (copied, then shortened)."""
    path = tmp_path / "short.toml"
    assert etsmc("scenarios", "--copy", "exp2_proposed_et", str(path)).returncode == 0
    text = path.read_text()
    assert "duration" in text
    lines = [("duration = 4.0" if line.strip().startswith("duration") else
              "steady_start = 2.0" if line.strip().startswith("steady_start") else line)
             for line in text.splitlines()]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_run_formats_index_export_animate(tmp_path):
    out = tmp_path / "out"
    p = etsmc("run", str(_short_scenario(tmp_path)), "--out", str(out), "--format", "png,svg",
              "--dpi", "60")
    assert p.returncode == 0, p.stderr
    for stem in ("position", "errors", "sliding", "inputs", "estimation", "intervals", "events"):
        assert (out / f"{stem}.png").exists() and (out / f"{stem}.svg").exists(), stem
    readme = (out / "README.md").read_text()
    assert "etsmc run" in readme and "--format png,svg" in readme
    assert "errors" in readme and "metrics.json" in readme and (out / "index.html").exists()

    p = etsmc("export", str(out), "--format", "csv")
    assert p.returncode == 0, p.stderr
    header = (out / "result.csv").read_text().splitlines()[0]
    assert header.startswith("t [s],x [m],y [m],theta [rad]") and "omega [rad/s]" in header

    p = etsmc("animate", str(out), "--out", str(tmp_path / "robot.gif"), "--speed", "2",
              "--fps", "5", "--dpi", "30")
    assert p.returncode == 0, p.stderr
    assert "Pillow" in p.stdout
    with Image.open(tmp_path / "robot.gif") as img:
        assert img.n_frames == 11  # 4 s at x2 and 5 fps, both ends


def test_output_commands_refuse_bad_input_in_one_line(tmp_path):
    for args, text in ((("run", "exp1_case1", "--out", str(tmp_path), "--format", "jpeg"),
                        "allowed: png, pdf, svg"),
                       (("run", "exp1_case1", "--out", str(tmp_path), "--dpi", "0"),
                        "dpi 0.0 out of range"),
                       (("export", str(tmp_path)), "no result to export"),
                       (("export", str(tmp_path), "--format", "xls"), "allowed: csv, parquet"),
                       (("animate", str(tmp_path)), "no saved run result.npz"),
                       (("reproduce", "--out", str(tmp_path), "--format", "tiff"),
                        "allowed: png, pdf, svg")):
        p = etsmc(*args)
        assert p.returncode == 2, (args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and text in p.stderr, (args, p.stderr)
