"""The command line: exit statuses, one-line errors, partial results on divergence."""

import json
import subprocess
import sys

import numpy as np
from helpers import cli as etsmc

from etsmc.config import load_scenario
from etsmc.result import Result


def test_run_writes_result_metrics_and_figures(tmp_path):
    """Through a real process, as a user runs it (the other tests run the commands in-process,
    :func:`helpers.cli`)."""
    p = subprocess.run([sys.executable, "-m", "etsmc.cli", "run", "exp1_case1", "--out",
                        str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    for name in ("result.npz", "result.json", "result_events.csv", "metrics.json", "errors.png",
                 "inputs.png"):
        assert (tmp_path / name).exists()
    meta = json.loads((tmp_path / "result.json").read_text())
    assert meta["status"] == "ok" and meta["etsmc_version"]
    assert meta["config"]["controller"]["beta1"] == 3.0
    res = Result.load(tmp_path)
    assert res.E.shape == (6001, 3) and res.r.shape == (6001, 2)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    from etsmc.metrics import METRICS

    assert set(metrics) == {m.json[0] for m in METRICS} | {"status", "diagnostics"}
    assert metrics["energy_applied"] == metrics["energy"]  # the ideal actuator
    assert metrics["actuator"]["saturated_time"] == 0.0  # the ideal actuator
    assert metrics["transmissions"]["events"] == 6001 == metrics["transmissions"]["continuous"]
    assert "event_times" not in metrics["transmissions"]  # per-event data: result_events.csv
    assert metrics["status"] == "ok" and metrics["diagnostics"]["run"] == []
    # the article's observer gains violate Theorem 1's condition: said once, in one line that
    # says where every row is
    assert "theorem1.kappa1" in {v["key"] for v in metrics["diagnostics"]["violated"]}
    from etsmc.checks import check

    violated = [r.key for r in check(load_scenario("exp1_case1")).violated]
    assert p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith(f"warning: exp1_case1: {len(violated)} of the "), p.stderr
    assert ", ".join(violated[:8]) in p.stderr and "'etsmc check exp1_case1'" in p.stderr
    assert str(tmp_path / "metrics.json") in p.stderr
    assert not (tmp_path / ".etsmc.lock").exists()  # the lock goes with the command


def test_bad_input_exit_2_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[surface]\nxi = 1.5\n")
    p = etsmc("run", str(bad), "--out", str(tmp_path / "o"))
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "bad.toml" in p.stderr and "surface.xi" in p.stderr
    assert "Traceback" not in p.stderr
    p = etsmc("run", str(tmp_path / "missing.toml"))
    assert p.returncode == 2 and "file not found" in p.stderr
    p = etsmc("reproduce", "exp9", "--out", str(tmp_path))
    assert p.returncode == 2 and "unknown experiment" in p.stderr


def test_divergence_exit_3_keeps_partial_result(tmp_path):
    sc = tmp_path / "div.toml"
    # A step ten times the article's destabilises the sampled loop; the run stops at the
    # error bound and what it computed up to then is still written.
    sc.write_text("[robot]\ninitial_pose = [-1.0, -1.0, 0.0]\n"
                  "[simulation]\nmax_error = 10.0\ndt = 0.1\nduration = 30.0\n")
    p = etsmc("run", str(sc), "--out", str(tmp_path / "o"), "--no-figures")
    assert p.returncode == 3, p.stderr
    assert "diverged" in p.stderr
    res = Result.load(tmp_path / "o")
    assert res.status == "diverged" and 1 < len(res.t) < 301
    assert np.all(np.isfinite(res.E))
    assert np.max(np.abs(res.E[-1, :2])) > 10.0


def test_usage_errors_are_one_line(tmp_path):
    for args in (("run",), ("run", "exp1_case1", "--bogus"), ("montecarlo", "x", "--runs", "0"),
                 ("nosuchcommand",), ("check",)):
        p = etsmc(*args)
        assert p.returncode == 2, args
        assert p.stderr.count("\n") == 1 and p.stderr.startswith("etsmc: error: "), p.stderr
        assert "Traceback" not in p.stderr


def test_version_schema_and_scenarios(tmp_path):
    from etsmc import __version__

    p = subprocess.run([sys.executable, "-m", "etsmc.cli", "--version"], capture_output=True,
                       text=True)
    assert p.returncode == 0 and p.stdout.strip() == f"etsmc {__version__}"
    p = etsmc("schema", "--out", str(tmp_path / "schema.json"))
    assert p.returncode == 0
    schema = json.loads((tmp_path / "schema.json").read_text())
    assert {"simulation", "controller", "trigger"} <= set(schema["properties"])
    p = etsmc("scenarios")
    assert p.returncode == 0 and "exp1_case1" in p.stdout and "exp1_case1.toml" in p.stdout
    p = etsmc("scenarios", "--copy", "exp2_proposed_et", str(tmp_path))
    assert p.returncode == 0
    copied = tmp_path / "exp2_proposed_et.toml"
    assert "delta" in copied.read_text()
    assert load_scenario(copied).name == "exp2_proposed_et"
    p = etsmc("scenarios", "--copy", "exp2_proposed_et", str(tmp_path))
    assert p.returncode == 2 and "already exists" in p.stderr
    p = etsmc("scenarios", "--copy", "nope", str(tmp_path))
    assert p.returncode == 2 and "no shipped scenario" in p.stderr
    p = etsmc("montecarlo", "--help")
    assert "[montecarlo]" in p.stdout


def test_unwritable_output_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = etsmc("run", "exp1_case1", "--out", str(blocker / "sub"), "--no-figures")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    p = etsmc("run", "exp1_case1", "--out", str(blocker), "--no-figures")
    assert p.returncode == 2 and "not a directory" in p.stderr


def test_full_disk_is_one_line(tmp_path, monkeypatch):
    """A write that fails half-way (disk full) is one line and exit 2, not a traceback."""
    import errno

    from typer.testing import CliRunner

    from etsmc import cli, result

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(result.Result, "save", full)
    out = CliRunner().invoke(cli.app, ["run", "exp1_case1", "--out", str(tmp_path), "--no-figures"])
    assert out.exit_code == 2
    assert "No space left on device" in out.output and "Traceback" not in out.output


def test_a_steady_window_after_the_run_is_said(tmp_path):
    """A run shorter than ``metrics.steady_start`` has no steady-state error: ``etsmc run`` and
    ``etsmc montecarlo`` say so before running instead of printing ``MAX -`` and a 0 % success
    rate without a reason."""
    path = tmp_path / "short.toml"
    path.write_text('name = "short"\n[simulation]\nduration = 5.0\n[montecarlo]\n'
                    '[[montecarlo.vary]]\nkey = "controller.k"\nlow = 0.5\nhigh = 2.0\n')
    for args in (["run", str(path), "--out", str(tmp_path / "r"), "--no-figures"],
                 ["montecarlo", str(path), "--runs", "4", "--out", str(tmp_path / "m"),
                  "--no-progress"]):
        r = etsmc(*args)
        assert r.returncode == 0, r.stderr
        assert ("metrics.steady_start = 30 s is after the end of the run (5 s)" in r.stderr), args
    # every run's steady-state error undefined, near-equal energies: the figures are still drawn
    assert (tmp_path / "m" / "histograms.png").exists()


# -- Quiet by default, loud when asked; files that say whose they are ---------------------------


def _short(tmp_path, name="short", extra=""):
    """Experiment 2's scenario (six violated conditions) over 2 s, as a file."""
    text = (f'name = "{name}"\n[simulation]\nduration = 2.0\n[metrics]\nsteady_start = 1.0\n'
            + extra)
    base = load_scenario("exp2_proposed_et").model_dump(mode="json")
    path = tmp_path / f"{name}.toml"
    import tomllib

    data = tomllib.loads(text)
    for section in ("observer", "controller", "trigger", "disturbance", "surface"):
        data.setdefault(section, {k: v for k, v in base[section].items() if v is not None})
    path.write_text(_toml(data))
    return path


def _toml(data: dict) -> str:
    """TOML text of a scenario's plain data (tables of scalars, lists and inline tables)."""
    def value(v):
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return json.dumps(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += [f"[{k}]", *(f"{kk} = {value(vv)}" for kk, vv in v.items())]
    return "\n".join(lines) + "\n"


def test_warnings_are_one_summary_line_quiet_and_verbose(tmp_path):
    """Before: one line of about 300 characters per violated condition (six here), with no way to
    turn them off. Now: one summary line naming the keys and where the rows are; nothing with
    --quiet; every row with --verbose."""
    from etsmc.checks import check

    path = _short(tmp_path)
    violated = [r.key for r in check(load_scenario(path)).violated]
    assert len(violated) >= 2  # the case is meaningful: several conditions fail
    p = etsmc("run", str(path), "--out", str(tmp_path / "a"), "--no-figures")
    assert p.returncode == 0, p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith(f"warning: short: {len(violated)} of the article's conditions")
    from etsmc.verbosity import MAX_KEYS

    shown = ", ".join(violated[:MAX_KEYS]) + (f" and {len(violated) - MAX_KEYS} more"
                                             if len(violated) > MAX_KEYS else "")
    assert f"({shown})" in lines[0]
    assert f"'etsmc check {path}'" in lines[0] and str(tmp_path / "a" / "metrics.json") in lines[0]
    p = etsmc("run", str(path), "--out", str(tmp_path / "b"), "--no-figures", "-q")
    assert p.returncode == 0 and p.stderr == "" and "short: ok" in p.stdout
    p = etsmc("run", str(path), "--out", str(tmp_path / "c"), "--no-figures", "--verbose")
    assert p.returncode == 0
    rows = [line for line in p.stderr.splitlines() if line.startswith("warning: short: ")
            and "of the article's conditions" not in line]
    assert len(rows) == len(violated) and len(p.stderr.splitlines()) == len(violated) + 1
    for args in (("check", "exp1_case1", "-q"), ("scenarios", "--quiet"),
                 ("schema", "--verbose")):
        assert etsmc(*args).returncode == 0, args  # every command takes them
    p = etsmc("run", str(path), "-q", "--verbose")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "exclude each other" in p.stderr


def test_the_library_warns_once_per_run_in_one_warning():
    """Before: ``etsmc.simulate`` issued one CheckWarning per violated condition (six for
    Experiment 2: twelve lines with Python's source lines). Now: one, with the report."""
    import warnings

    import etsmc
    from etsmc.checks import CheckWarning

    sc = etsmc.load_scenario("exp2_proposed_et").replace(**{"simulation.duration": 1.0})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = etsmc.simulate(sc)
    checks = [w for w in caught if issubclass(w.category, CheckWarning)]
    assert len(checks) == 1
    w = checks[0]
    assert w.filename == __file__  # the caller's line, not etsmc's
    assert w.message.report.scenario == sc.name
    keys = [r.key for r in w.message.report.violated]
    assert keys == [v["key"] for v in res.diagnostics["violated"]] and len(keys) >= 2
    assert "etsmc check SCENARIO" in str(w.message) and "\n" not in str(w.message)
    with warnings.catch_warnings(record=True) as caught:  # Python's default: once per line
        warnings.simplefilter("default")
        for _ in range(3):
            etsmc.simulate(sc)
    assert len([w for w in caught if issubclass(w.category, CheckWarning)]) == 1


def test_check_exits_0_unless_strict(tmp_path):
    """Before: exit 4 on the article's own scenarios, which stopped every ``set -e`` script."""
    for name in ("exp1_case1", "exp2_proposed_et"):
        p = etsmc("check", name)
        assert p.returncode == 0 and "NO" in p.stdout, p.stderr
        assert etsmc("check", name, "--strict").returncode == 4
    assert etsmc("check", "line", "--strict", "--json").returncode in (0, 4)


def test_check_opens_the_mujoco_model_run_opens(tmp_path):
    """Before: ``etsmc check`` printed its report (exit 4) for a model ``run`` refuses."""
    for extra, text in (('[plant]\nkind = "mujoco"\nmodel = "missing.xml"\n',
                         "MJCF file not found"),
                        ('[plant]\nkind = "mujoco"\n[actuator]\nkind = "limited"\n'
                         "wheel_radius = 0.2\n", "actuator.wheel_radius = 0.2 m")):
        path = _short(tmp_path, "model", extra)
        for args in (("check", path), ("run", path, "--out", tmp_path / "o", "--no-figures")):
            p = etsmc(*args)
            assert p.returncode == 2 and p.stderr.count("\n") == 1, (args, p.stderr)
            assert text in p.stderr and f"{path}: plant: " in p.stderr, p.stderr
        assert not (tmp_path / "o").exists()  # a refused model writes nothing
    ok = _short(tmp_path, "mj", '[plant]\nkind = "mujoco"\n')
    assert etsmc("check", ok).returncode == 0


def test_a_copy_says_its_own_name(tmp_path):
    """Before: ``--copy exp1_case1 mine.toml`` kept ``name = "exp1_case1"``."""
    p = etsmc("scenarios", "--copy", "exp1_case1", tmp_path / "mine.toml")
    assert p.returncode == 0, p.stderr
    text = (tmp_path / "mine.toml").read_text()
    assert text.startswith("# copied from etsmc's shipped scenario 'exp1_case1'")
    assert load_scenario(tmp_path / "mine.toml").name == "mine"
    assert text.count("\nname = ") == 1
    shipped = load_scenario("exp1_case1").model_dump(mode="json")
    copied = load_scenario(tmp_path / "mine.toml").model_dump(mode="json")
    assert {**copied, "name": "exp1_case1"} == shipped  # nothing else changed
    from etsmc.cli import renamed

    assert 'name = "x \\"y\\""' in renamed('# c\n[simulation]\ndt = 0.01\n', 'x "y"', "o")
    assert load_scenario(tmp_path / "mine.toml").name == "mine"
    p = etsmc("scenarios", "--copy", "exp1_case1", tmp_path / "nodir" / "mine.toml")
    assert p.returncode == 2 and "no such directory" in p.stderr


def test_run_defaults_to_a_folder_named_after_the_scenario(tmp_path):
    """Before: ``etsmc run`` wrote to ``out/``, the folder ``etsmc reproduce`` writes, and
    rewrote its index."""
    from etsmc.cli import path_name

    path = _short(tmp_path, "weird")
    path.write_text(path.read_text().replace('name = "weird"', 'name = "my run/../x"'))
    p = etsmc("run", path, "--no-figures", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "runs" / "my_run_.._x" / "result.npz").exists()
    assert not (tmp_path / "out").exists()
    assert "-> runs/my_run_.._x" in p.stdout
    assert path_name("..") == "scenario" and path_name("a b\nc") == "a_b_c"
    assert path_name("x" * 300) == "x" * 100


def test_a_live_lock_refuses_a_stale_one_is_taken_over(tmp_path):
    """Two processes: one holds the folder's lock (through :mod:`etsmc.lock`), a real
    ``etsmc montecarlo --resume`` is refused in one line naming the folder, the pid and the
    command; once the holder is killed (its lock left behind), the next command takes it over
    with a warning and removes it at its end."""
    import os
    import signal

    scenario = _short(tmp_path, "mc", '[montecarlo]\n[[montecarlo.vary]]\nkey = "controller.k"\n'
                                      "low = 0.5\nhigh = 2.0\n")
    out = tmp_path / "study"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom etsmc.lock import locked\n"
         f"with locked({str(out)!r}, 'etsmc montecarlo holder'):\n"
         "    print('held', flush=True)\n    time.sleep(600)\n"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        args = [sys.executable, "-m", "etsmc.cli", "montecarlo", str(scenario), "--runs", "2",
                "--workers", "1", "--no-progress", "--out", str(out)]
        p = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=300)
        assert p.returncode == 2, p.stderr
        assert p.stderr.count("\n") == 1 and "warning" not in p.stderr, p.stderr
        assert (f"{out}: locked by another etsmc command (pid {holder.pid}: etsmc montecarlo "
                "holder)") in p.stderr
        assert not (out / "manifest.json").exists()  # refused before writing anything
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
    assert (out / ".etsmc.lock").exists()  # the killed holder could not remove it
    p = etsmc(*args[3:])
    assert p.returncode == 0, p.stderr
    assert f"took over the lock left by a command that is no longer running (pid {holder.pid}" \
        in p.stderr
    assert not (out / ".etsmc.lock").exists() and (out / "runs.csv").exists()


def test_two_processes_take_one_lock_at_once(tmp_path):
    """Of two processes that create the lock at the same moment (both past their imports, met at
    a barrier of files), exactly one holds it; the other is refused naming the holder."""
    folder = tmp_path / "out"
    folder.mkdir()
    code = ("import sys, time\nfrom pathlib import Path\n"
            "from etsmc.lock import FolderLocked, locked\n"
            f"here = Path({str(tmp_path)!r})\n(here / f'ready{{sys.argv[1]}}').touch()\n"
            "while len(list(here.glob('ready*'))) < 2:\n    time.sleep(0.001)\n"
            "try:\n"
            f"    with locked({str(folder)!r}, 'racer ' + sys.argv[1]):\n"
            "        time.sleep(2.0)\n        print('held')\n"
            "except FolderLocked as exc:\n    print('refused', exc)\n")
    racers = [subprocess.Popen([sys.executable, "-c", code, str(i)], stdout=subprocess.PIPE,
                               text=True) for i in range(2)]
    said = [r.communicate(timeout=300)[0].strip() for r in racers]
    assert sorted(s.split()[0] for s in said) == ["held", "refused"], said
    refused = next(s for s in said if s.startswith("refused"))
    assert f"{folder}: locked by another etsmc command (pid " in refused and "racer" in refused
    assert not (folder / ".etsmc.lock").exists()


def test_the_lock_goes_with_an_error_a_ctrl_c_and_a_refusal(tmp_path, monkeypatch):
    """Exit 3 (a diverged run), a Ctrl-C (exit 130) and exit 2 (``on_violation = "error"``)
    remove the lock; the refused run leaves no folder behind."""
    sc = tmp_path / "div.toml"
    sc.write_text("[robot]\ninitial_pose = [-1.0, -1.0, 0.0]\n"
                  "[simulation]\nmax_error = 10.0\ndt = 0.1\nduration = 30.0\n")
    p = etsmc("run", sc, "--out", tmp_path / "o", "--no-figures")
    assert p.returncode == 3 and not (tmp_path / "o" / ".etsmc.lock").exists()
    assert p.stderr.splitlines()[-1].startswith("etsmc: error: ")  # the warnings before it
    seen = []

    def interrupted(*args, **kwargs):
        seen.append((tmp_path / "c" / ".etsmc.lock").exists())
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(sys.modules["etsmc.simulate"], "simulate", interrupted)
        p = etsmc("run", sc, "--out", tmp_path / "c", "--no-figures")
    assert p.returncode == 130 and seen == [True], (p.returncode, p.stderr)
    assert p.stderr.splitlines()[-1] == "etsmc: interrupted"
    assert not (tmp_path / "c" / ".etsmc.lock").exists()
    strict = _short(tmp_path, "strict", "")
    strict.write_text(strict.read_text().replace("duration = 2.0",
                                                 'duration = 2.0\non_violation = "error"'))
    p = etsmc("run", strict, "--out", tmp_path / "s", "--no-figures")
    assert p.returncode == 2 and p.stderr.count("\n") == 1
    assert not (tmp_path / "s").exists()


def test_study_names_are_in_the_help():
    """Before: ``etsmc --help`` named no study, ``etsmc study --help`` only one of four."""
    from etsmc.experiments.studies import STUDIES

    for args in (("--help",), ("study", "--help")):
        p = etsmc(*args)
        assert p.returncode == 0
        text = " ".join(p.stdout.split())
        assert all(name in text for name in STUDIES), (args, p.stdout)


def test_python_warnings_once_and_on_one_line(monkeypatch):
    """Any Python warning during a command is one line, said once however often it is issued,
    without Python's source line; --verbose adds its category and place."""
    import warnings

    from etsmc import cli

    def noisy(*args, **kwargs):
        for _ in range(3):
            warnings.warn("two\nlines", RuntimeWarning, stacklevel=1)

    monkeypatch.setitem(cli.__dict__, "shipped_scenarios", lambda: noisy() or [])
    p = etsmc("scenarios")
    assert p.returncode == 0 and p.stderr == "warning: two lines\n", p.stderr
    p = etsmc("scenarios", "--verbose")
    assert p.stderr.startswith("warning: two lines (RuntimeWarning, ") and p.stderr.count("\n") == 1


def test_every_help_lists_quiet_and_verbose_and_they_go_before_the_command_too(tmp_path):
    """Each command's --help lists --quiet / -q and --verbose, so does etsmc --help (with where
    they go); 'etsmc -q COMMAND' is 'etsmc COMMAND -q', and the two levels together exit 2."""
    from etsmc.cli import app

    names = [c.name or c.callback.__name__ for c in app.registered_commands]
    for args in ([], *([name] for name in names)):
        text = etsmc(*args, "--help").stdout
        assert all(opt in text for opt in ("-q, --quiet", "--verbose")), args
    assert "'etsmc -q run ...'" in " ".join(etsmc("--help").stdout.split())
    path = _short(tmp_path)
    for where in (("-q", "run", str(path)), ("run", str(path), "-q")):
        p = etsmc(*where, "--out", str(tmp_path / where[0]), "--no-figures")
        assert (p.returncode, p.stderr) == (0, "")
    loud = etsmc("--verbose", "check", str(path))
    assert loud.returncode == 0
    for args in (("-q", "check", str(path), "--verbose"), ("--verbose", "check", str(path), "-q"),
                 ("-q", "--verbose", "check", str(path))):
        p = etsmc(*args)
        assert p.returncode == 2
        assert p.stderr == "etsmc: error: --quiet and --verbose exclude each other\n"


def test_export_of_a_missing_folder_says_no_such_folder(tmp_path):
    p = etsmc("export", str(tmp_path / "nowhere_dir"), "--format", "csv")
    assert p.returncode == 2
    assert p.stderr == f"etsmc: error: {tmp_path / 'nowhere_dir'}: no such folder\n"


def test_bench_help_names_every_tier_of_the_shipped_suite():
    from etsmc.bench import load_suite

    p = etsmc("bench", "--help")
    assert p.returncode == 0, p.stderr
    text = " ".join(p.stdout.replace("│", " ").split())
    tiers = list(load_suite("v1").tiers)
    assert "mujoco" in tiers
    assert f"Tier of the suite: {', '.join(tiers[:-1])} or {tiers[-1]}" in text, text
