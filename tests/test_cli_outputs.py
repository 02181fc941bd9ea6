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


def _shortened(tmp_path, name: str, duration: float):
    """The shipped scenario ``name`` copied and shortened to ``duration`` s."""
    path = tmp_path / f"{name}.toml"
    assert etsmc("scenarios", "--copy", name, str(path)).returncode == 0
    lines = [(f"duration = {duration}" if line.strip().startswith("duration") else
              f"steady_start = {duration / 2}" if line.strip().startswith("steady_start")
              else line) for line in path.read_text().splitlines()]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_new_run_replaces_the_previous_runs_files_wholly(tmp_path):
    """The new-user trial: a run with PNG and PDF figures, its animation and CSV export in the
    folder, then another, shorter scenario into the same folder: nothing of the first run is
    left or indexed; a file etsmc never wrote stays and is listed apart."""
    out = tmp_path / "F"
    first = etsmc("run", str(_shortened(tmp_path, "exp2_proposed_et", 4.0)), "--out", str(out),
                  "--format", "png,pdf", "--dpi", "40")
    assert first.returncode == 0, first.stderr
    assert etsmc("animate", str(out), "--out", str(out / "robot.gif"), "--fps", "2",
                 "--dpi", "20").returncode == 0
    assert etsmc("export", str(out), "--format", "csv").returncode == 0
    (out / "notes.txt").write_text("my own notes\n")
    old = {p.name for p in out.iterdir()}
    assert {"result.csv", "robot.gif", "position.pdf", "events.png"} <= old

    second = etsmc("run", str(_shortened(tmp_path, "exp1_case1", 2.0)), "--out", str(out),
                   "--dpi", "40")
    assert second.returncode == 0, second.stderr
    now = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    assert not now & {"result.csv", "robot.gif", "events.png", "intervals.png"}, now
    assert not [n for n in now if n.endswith(".pdf")], now
    assert {"result.npz", "result.json", "metrics.json", "position.png", "notes.txt",
            "README.md", "index.html"} <= now
    from etsmc.result import load_result

    assert load_result(out).t[-1] == 2.0
    readme = (out / "README.md").read_text()
    for gone in ("result.csv", "robot.gif", ".pdf", "events.png"):
        assert gone not in readme and gone not in (out / "index.html").read_text(), gone
    foreign = readme.split("### Files not written by etsmc")[1]
    assert "notes.txt" in foreign and "position.png" not in foreign
    assert "notes.txt" not in readme.split("### Files not written by etsmc")[0]


def test_a_run_into_a_folder_of_an_older_etsmc_replaces_its_fixed_names(tmp_path):
    """A run folder without the record of its files (an older etsmc wrote it): the files a run
    and an export write under fixed names go, any other file stays."""
    out = tmp_path / "F"
    scenario = _shortened(tmp_path, "exp2_proposed_et", 2.0)
    assert etsmc("run", str(scenario), "--out", str(out), "--format", "png,svg",
                 "--dpi", "40").returncode == 0
    assert etsmc("export", str(out), "--format", "csv").returncode == 0
    from etsmc.result import OUTPUTS_FILE

    (out / OUTPUTS_FILE).unlink()
    (out / "mine.svg").write_text("<svg/>")
    p = etsmc("run", str(scenario), "--out", str(out), "--dpi", "40")
    assert p.returncode == 0, p.stderr
    names = {q.name for q in out.iterdir()}
    assert "result.csv" not in names and "position.svg" not in names and "mine.svg" in names
    assert "position.png" in names and OUTPUTS_FILE in names
