"""A corpus of bad inputs through the real command line: each one exits 2 with exactly one line
on stderr, no traceback, and the line names the file, the key and the allowed range or values.

Run with ``-s`` to see each case's message (``case: message``); with ``ETSMC_CORPUS_LOG=FILE``
the messages are also appended to FILE.
"""

from __future__ import annotations

import errno
import io
import json
import math
import os
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from etsmc.cli import app

# A valid scenario whose theory checks pass (Nath's scheme states no conditions), short enough
# to run: cases that fail after loading print nothing else.
QUIET = """\
name = "quiet"
[simulation]
dt = 0.002
duration = 1.0
[observer]
kind = "none"
[controller]
kind = "nath"
[trigger]
kind = "nath"
[metrics]
steady_start = 0.5
"""


@dataclass
class Case:
    """One bad input: the scenario text (or bytes, or a setup), the command, what the line says."""

    text: str | bytes | None
    expect: list[str]
    command: str = "run"
    args: list[str] = field(default_factory=list)
    names: str = "file"
    """What the line must name besides the key: the scenario ``file``, the ``out`` folder, or
    nothing more (``none``: usage errors name the option, a missing name the shipped ones)."""


def vary(lines: str) -> str:
    return QUIET + "[[montecarlo.vary]]\n" + lines + "\n"


CASES: dict[str, Case] = {
    # NaN and infinity, wherever a number goes
    "nan_float": Case("[surface]\nxi = nan\n", ["surface.xi", "finite number", "0 < xi < 1",
                                                 "got nan"]),
    "inf_float": Case("[simulation]\ndt = inf\n", ["simulation.dt", "dt > 0", "got inf"]),
    "neg_inf_in_pose": Case("[robot]\ninitial_pose = [0, -inf, 0]\n",
                            ["robot.initial_pose.1", "finite number", "got -inf"]),
    "nan_in_sinusoid": Case("[disturbance.d1]\nsinusoids = [{amplitude = nan, frequency = 1}]\n",
                            ["disturbance.d1.sinusoids.0.amplitude", "finite number"]),
    "inf_in_gain_pair": Case("[observer]\nkappa1 = [3, inf]\n",
                             ["observer.kappa1.1", "kappa1 > 0", "got inf"]),
    "nan_max_error": Case("[simulation]\nmax_error = nan\n",
                          ["simulation.max_error", "max_error > 0", "got nan"]),
    "nan_variation_bound": Case(vary("key = 'controller.k'\nlow = nan"),
                                ["montecarlo.vary.0.low", "finite number", "got nan"]),
    # strict types
    "string_for_float": Case("[surface]\nxi = '0.5'\n",
                             ["surface.xi", "must be a number", "0 < xi < 1", "'0.5' (a string)"]),
    "bool_for_float": Case("[controller]\nk = true\n",
                           ["controller.k", "must be a number", "k > 0", "true (a boolean)"]),
    "string_in_pair": Case("[observer]\nmu1 = ['10', 10]\n",
                           ["observer.mu1.0", "must be a number", "mu1 > 0"]),
    "bool_for_int": Case("[channel]\nseed = false\n",
                         ["channel.seed", "must be an integer", "seed >= 0", "false"]),
    "number_for_string": Case("name = 3\n", ["name", "must be a string", "got 3"]),
    "date_for_float": Case("[simulation]\nduration = 1979-05-27\n",
                           ["simulation.duration", "duration > 0", "'1979-05-27'"]),
    "table_for_number": Case("[simulation]\ndt = { a = 1 }\n",
                             ["simulation.dt", "dt > 0", "a table"]),
    "float_for_int": Case("[channel]\ndelay_steps = 1.5\n",
                          ["channel.delay_steps", "must be an integer", "delay_steps >= 0",
                           "got 1.5"]),
    "integral_float_for_int": Case("[channel]\nseed = 2.0\n",
                                   ["channel.seed", "must be an integer", "got 2.0"]),
    # out of range, every section
    "simulation_dt": Case("[simulation]\ndt = -0.01\n", ["simulation.dt", "dt > 0", "-0.01"]),
    "simulation_duration": Case("[simulation]\nduration = 0\n",
                                ["simulation.duration", "duration > 0", "got 0"]),
    "simulation_max_error": Case("[simulation]\nmax_error = -1\n",
                                 ["simulation.max_error", "max_error > 0", "got -1"]),
    "reference_frequency": Case("[reference.v]\nsinusoids = [{amplitude = 1, frequency = -1}]\n",
                                ["reference.v.sinusoids.0.frequency", "frequency >= 0"]),
    "disturbance_frequency": Case("[disturbance.d2]\nsinusoids = [{amplitude = 1, "
                                  "frequency = -2}]\n",
                                  ["disturbance.d2.sinusoids.0.frequency", "frequency >= 0"]),
    "surface_xi": Case("[surface]\nxi = 1.2\n", ["surface.xi must satisfy 0 < xi < 1, got 1.2"]),
    "surface_lam": Case("[surface]\nlam = 0\n", ["surface.lam", "lam > 0", "got 0"]),
    "surface_k1": Case("[surface]\nk1 = -0.5\n", ["surface.k1", "k1 >= 0", "got -0.5"]),
    "observer_adaptive_mu3": Case("[observer]\nmu3 = [0.1, 1.5]\n",
                                  ["observer.mu3.1", "0 < mu3 < 1", "got 1.5"]),
    "observer_adaptive_rho0": Case("[observer]\nrho0 = [-1, 0]\n",
                                   ["observer.rho0.0", "rho0 >= 0", "got -1"]),
    "observer_do1_lam2": Case("[observer]\nkind = 'do1'\nlam2 = 0\n",
                              ["observer.lam2", "lam2 > 0"]),
    "observer_do2_a": Case("[observer]\nkind = 'do2'\na = 0.4\n",
                           ["observer.a", "0.5 < a < 1", "got 0.4"]),
    "observer_do2_b": Case("[observer]\nkind = 'do2'\nb = 2\n", ["observer.b", "1 < b < 1.5"]),
    "controller_proposed_lam_s": Case("[controller]\nlam_s = -0.1\n",
                                      ["controller.lam_s", "lam_s >= 0"]),
    "controller_fc_gamma": Case("[controller]\nkind = 'fc'\ngamma = 1\n",
                                ["controller.gamma", "0 < gamma < 1", "got 1"]),
    "controller_fsmc_det_min": Case("[controller]\nkind = 'fsmc'\ndet_min = 0\n",
                                    ["controller.det_min", "det_min > 0"]),
    "controller_nath_d_m": Case("[controller]\nkind = 'nath'\nd_m = -1\n",
                                ["controller.d_m", "d_m > 0"]),
    "controller_proposed_et_beta3": Case("[controller]\nkind = 'proposed_et'\nbeta3 = 0\n",
                                         ["controller.beta3", "beta3 > 0"]),
    "trigger_periodic_period": Case("[trigger]\nkind = 'periodic'\nperiod = 0\n",
                                    ["trigger.period", "period > 0"]),
    "trigger_article_delta": Case("[trigger]\nkind = 'article'\ndelta = -0.02\n",
                                  ["trigger.delta", "delta > 0", "-0.02"]),
    "trigger_nath_varpi": Case("[trigger]\nkind = 'nath'\nvarpi = -1\n",
                               ["trigger.varpi", "varpi >= 0"]),
    "channel_loss": Case("[channel]\nloss = 1.5\n", ["channel.loss", "0 <= loss <= 1", "1.5"]),
    "metrics_settle_fraction": Case("[metrics]\nsettle_fraction = 0\n",
                                    ["metrics.settle_fraction", "0 < settle_fraction < 1"]),
    "metrics_steady_start": Case("[metrics]\nsteady_start = -1\n",
                                 ["metrics.steady_start", "steady_start >= 0"]),
    "metrics_settle_band": Case("[metrics]\nsettle_band = 0\n",
                                ["metrics.settle_band", "settle_band > 0"]),
    "montecarlo_max_position_error": Case("[montecarlo]\nmax_position_error = 0\n",
                                          ["montecarlo.max_position_error",
                                           "max_position_error > 0"]),
    # unknown keys, kinds and values
    "unknown_key": Case("[controller]\nbogus = 1\n",
                        ["controller.bogus", "not a key of [controller]", "allowed: kind, beta"]),
    "unknown_section": Case("[nonsense]\na = 1\n", ["nonsense", "allowed: name, description"]),
    "misspelt_top_key": Case("nmae = 'x'\n", ["nmae", "allowed: name"]),
    "key_of_another_kind": Case("[controller]\nkind = 'fsmc'\nbeta1 = 1\n",
                                ["controller.beta1", "allowed: kind, k1, k2"]),
    "unknown_observer_kind": Case("[observer]\nkind = 'magic'\n",
                                  ["observer.kind", "'adaptive', 'do1', 'do2', 'none'",
                                   "'magic'"]),
    "unknown_trigger_kind": Case("[trigger]\nkind = 'sometimes'\n",
                                 ["trigger.kind", "'article', 'every_step', 'nath', 'periodic'"]),
    "kind_not_a_string": Case("[controller]\nkind = 3\n", ["controller.kind", "'proposed'"]),
    "unknown_integrator": Case("[simulation]\nintegrator = 'rk45'\n",
                               ["simulation.integrator", "'euler', 'rk4'", "'rk45'"]),
    "unknown_switching": Case("[controller]\nswitching = 'sigmoid'\n",
                              ["controller.switching", "'sign', 'boundary_layer', 'tanh'"]),
    "unknown_on_violation": Case("[simulation]\non_violation = 'ignore'\n",
                                 ["simulation.on_violation", "'warn', 'error'"]),
    # shapes
    "short_pose": Case("[robot]\ninitial_pose = [1, 2]\n",
                       ["robot.initial_pose", "array of 3 numbers", "got [1, 2]"]),
    "long_pair": Case("[observer]\nkappa1 = [1, 2, 3]\n",
                      ["observer.kappa1", "array of 2 numbers"]),
    "older_pair_too_long": Case("[controller]\nbeta = [1, 2, 3]\n",
                                ["controller.beta", "older name of controller.beta1",
                                 "array of 2 numbers"]),
    "scalar_for_pose": Case("[robot]\ninitial_pose = 3\n",
                            ["robot.initial_pose", "array of 3 numbers", "got 3"]),
    "value_for_section": Case("simulation = 3\n", ["simulation", "must be a table", "got 3"]),
    "missing_required": Case("[disturbance.d1]\nsinusoids = [{amplitude = 1}]\n",
                             ["disturbance.d1.sinusoids.0.frequency", "is required"]),
    # the grid
    "too_many_steps": Case("[simulation]\ndt = 1e-7\nduration = 60\n",
                           ["simulation", "6e+08 steps", "limit of 10,000,000 steps",
                            "GB of memory"]),
    "delay_too_long": Case("[simulation]\ndt = 0.01\nduration = 1\n[channel]\n"
                           "delay_steps = 500\n",
                           ["channel.delay_steps", "0 <= delay_steps <= 100", "got 500"]),
    "dt_exceeds_duration": Case("[simulation]\ndt = 2\nduration = 1\n",
                                ["simulation.dt", "0 < dt <= duration = 1", "got 2"]),
    # files
    "malformed_toml": Case("[simulation\n", ["malformed TOML", "line 1"]),
    "duplicate_key": Case("name = 'a'\nname = 'b'\n", ["malformed TOML", "line 2"]),
    "binary_file": Case(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ["a binary file, not TOML text"]),
    "non_utf8_file": Case("name = 'caf\xe9'\n".encode("latin-1"),
                          ["not UTF-8 text", "byte 0xe9 at line 1, column 12"]),
    "too_large_file": Case(b"#" * 1_000_001, ["too large for a scenario file", "1,000,000"]),
    "missing_file": Case(None, ["file not found"]),
    "directory_as_scenario": Case(None, ["is a directory, not a scenario file"]),
    "empty_path": Case(None, ["empty scenario path", "exp1_case1"], names="none"),
    "unknown_shipped_name": Case(None, ["exp9", "no shipped scenario", "exp1_case1"],
                                 names="none"),
    # Monte Carlo variations, through etsmc montecarlo
    "mc_no_such_key": Case(vary("key = 'controller.nope'"),
                           ["montecarlo.vary.0.key = 'controller.nope'", "no such key"],
                           command="montecarlo"),
    "mc_fixed_section": Case(vary("key = 'simulation.dt'"),
                             ["montecarlo.vary.0.key = 'simulation.dt'", "cannot vary"],
                             command="montecarlo"),
    "mc_integer_key": Case(vary("key = 'channel.delay_steps'"),
                           ["montecarlo.vary.0.key", "only real-valued keys can vary"],
                           command="montecarlo"),
    "mc_uniform_leaves_range": Case(vary("key = 'surface.xi'\nlow = 0.5\nhigh = 1.5"),
                                    ["montecarlo.vary.0.key = 'surface.xi'",
                                     "gives values in [0.5, 1.5]", "0 < xi < 1"],
                                    command="montecarlo"),
    "mc_low_end_leaves_range": Case(vary("key = 'surface.xi'\nlow = 0\nhigh = 0.5"),
                                    ["montecarlo.vary.0.key = 'surface.xi'",
                                     "gives values in [0, 0.5]", "0 < xi < 1"],
                                    command="montecarlo"),
    "mc_scale_leaves_range": Case(vary("key = 'controller.lam'\nmode = 'scale'\nlow = -1\n"
                                       "high = 2"),
                                  ["montecarlo.vary.0.key = 'controller.lam'",
                                   "times the nominal 1", "[-1, 2]", "lam > 0"],
                                  command="montecarlo"),
    "mc_offset_leaves_range": Case(vary("key = 'channel.loss'\nmode = 'offset'\nlow = 0\n"
                                        "high = 2"),
                                   ["montecarlo.vary.0.key = 'channel.loss'", "[0, 2]",
                                    "0 <= loss <= 1"], command="montecarlo"),
    "mc_normal_unbounded": Case(vary("key = 'surface.xi'\ndist = 'normal'\nmean = 0.5\n"
                                     "std = 0.1"),
                                ["montecarlo.vary.0.key = 'surface.xi'", "is unbounded",
                                 "0 < xi < 1", "give low/high to truncate it"],
                                command="montecarlo"),
    "mc_loguniform_low_zero": Case(vary("key = 'controller.lam'\ndist = 'loguniform'\nlow = 0\n"
                                        "high = 1"),
                                   ["montecarlo.vary.0", "loguniform needs 0 < low <= high"],
                                   command="montecarlo"),
    "mc_low_above_high": Case(vary("key = 'controller.lam'\nlow = 2\nhigh = 1"),
                              ["montecarlo.vary.0", "low = 2 must not exceed high = 1"],
                              command="montecarlo"),
    "mc_disc_pose_wrong_key": Case(vary("key = 'controller.lam'\ndist = 'disc_pose'"),
                                   ["montecarlo.vary.0", "disc_pose applies to key = "
                                    "'robot.initial_pose' only"], command="montecarlo"),
    "mc_heading_not_finite": Case(vary("key = 'robot.initial_pose'\ndist = 'disc_pose'\n"
                                       "high = inf"),
                                  ["montecarlo.vary.0.high", "finite number", "got inf"],
                                  command="montecarlo"),
    "mc_unknown_dist": Case(vary("key = 'controller.lam'\ndist = 'cauchy'"),
                            ["montecarlo.vary.0.dist", "'uniform', 'normal', 'loguniform', "
                             "'disc_pose'"], command="montecarlo"),
    "mc_key_twice": Case(vary("key = 'controller.lam'") + "[[montecarlo.vary]]\n"
                         "key = 'controller.lam'\n",
                         ["montecarlo.vary.1.key = 'controller.lam' overlaps montecarlo.vary.0",
                          "a key may vary once"], command="montecarlo"),
    "mc_metrics_key": Case(vary("key = 'metrics.steady_start'"),
                           ["'metrics.steady_start'", "the metric definitions", "cannot vary"],
                           command="montecarlo"),
    "mc_nothing_to_sample": Case(QUIET + "[montecarlo]\nmax_position_error = 0.01\n",
                                 ["[montecarlo] has no 'vary' entries"], command="montecarlo"),
    # usage errors
    "usage_missing_argument": Case(None, ["run", "Missing argument", "scenario"], args=["run"],
                                   names="none"),
    "usage_unknown_option": Case(QUIET, ["run", "No such option", "--bogus"], args=["--bogus"],
                                 names="none"),
    "usage_bad_integer": Case(QUIET, ["montecarlo", "--runs", "valid integer"],
                              command="montecarlo", args=["--runs", "abc"], names="none"),
    "usage_runs_zero": Case(QUIET, ["montecarlo", "--runs", "greater than or equal to 1"],
                            command="montecarlo", args=["--runs", "0"], names="none"),
    "usage_unknown_command": Case(None, ["No such command", "frobnicate"], args=["frobnicate"],
                                  names="none"),
    # output folders
    "out_is_a_file": Case(QUIET, ["not a directory"], names="out"),
    "out_under_a_file": Case(QUIET, ["cannot create output directory", "Not a directory"],
                             names="out"),
    "out_read_only": Case(QUIET, ["not writable"], names="out"),
    "out_full": Case(QUIET, ["cannot write", "No space left on device"], names="out"),
}


# --------------------------------------------------------------------------- references
# Sizes and speeds beyond physical sense, corners a radius does not fit, splines scipy cannot
# build: refused at load, the key and the limit named (etsmc.references).


def reference(table: str) -> str:
    return QUIET + "[reference]\n" + table + "\n"


CASES.update({
    "ref_speed_1e300": Case(reference('kind = "line"\nspeed = 1e300'),
                            ["reference.speed", "0 < speed <= 100", "got 1e+300"]),
    "ref_size_1e200": Case(reference('kind = "figure_eight"\nhalf_width = 1e200'),
                           ["reference.half_width", "<= 1000000", "got 1e+200"]),
    "ref_unicycle_v_1e300": Case(reference("v = { constant = 1e300 }"),
                                 ["reference.v", "1e+300 m/s", "more than the 100 m/s"]),
    "ref_unicycle_pose_1e200": Case(reference("initial_pose = [1e200, 0, 0]"),
                                    ["reference.initial_pose.0", "<= 1000000", "got 1e+200"]),
    "ref_signal_frequency": Case(reference(
        "omega = { constant = 0.4, sinusoids = [{amplitude = 0.1, frequency = 1e6}] }"),
        ["reference.omega.sinusoids.0.frequency", "1e+06 rad/s", "1000 rad/s"]),
    "ref_figure_eight_too_fast": Case(reference('kind = "figure_eight"\nperiod = 0.01'),
                                      ["reference.period", "1777 m/s", "at least 0.1777 s"]),
    "ref_polyline_radius_does_not_fit": Case(reference(
        'kind = "polyline"\npoints = [[0, 0], [4, 0], [4, 1], [0, 1]]\nspeed = 0.5\n'
        "radius = 0.8\nclosed = true"),
        ["reference.radius = 0.8 m does not fit", "reference.points.1 and reference.points.2",
         "largest radius that fits every corner is 0.5 m"]),
    "ref_polyline_far_point": Case(reference(
        'kind = "polyline"\npoints = [[0, 0], [1e200, 0]]\nspeed = 1'),
        ["reference.points.1.0", "<= 1000000", "got 1e+200"]),
    "ref_waypoints_spline_swings_away": Case(reference(
        'kind = "waypoints"\npoints = [[0, 0], [1, 1], [2, 0], [3, 1], [4, 0]]\nspeed = 0.4\n'
        "closed = true"), ["reference.points", "between reference.points.4 and "
                           "reference.points.0", "degree = 3"]),
    "ref_waypoints_spline_singular": Case(reference(
        'kind = "waypoints"\npoints = [[0, 0], [3, 0], [5, 1.5], [4, 4], [1, 4], [-1, 2]]\n'
        "times = [0, 1, 2, 3, 4, 1e300]"),
        ["reference.points: no open degree-5 spline passes through these 6 points",
         "t = [0, 1, 2, 3, 4, 1e+300] s", "Colocation matrix is singular"]),
})


def _invoke(name: str, case: Case, tmp_path: Path, monkeypatch) -> tuple[object, Path, Path]:
    """Set the case up, run the command line in-process; the result, scenario path and out."""
    path = tmp_path / f"{name}.toml"
    out = tmp_path / "out"
    if isinstance(case.text, bytes):
        path.write_bytes(case.text)
    elif case.text is not None:
        path.write_text(case.text, encoding="utf-8")
    if name == "directory_as_scenario":
        path.mkdir()
    elif name == "empty_path":
        path = Path("")
    elif name == "unknown_shipped_name":
        path = Path("exp9")
    elif name == "out_is_a_file":
        out.write_text("x")
    elif name == "out_under_a_file":
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "out"
    elif name == "out_read_only":
        if os.geteuid() == 0:
            pytest.skip("root can write to a read-only folder")
        out.mkdir()
        out.chmod(0o500)
    elif name == "out_full":
        def full(*args, **kwargs):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr("etsmc.result.Result.save", full)
    if name.startswith("usage_") and case.text is None:
        argv = case.args
    else:
        argv = [case.command, str(path) if name != "empty_path" else "", "--out", str(out),
                *(["--no-figures"] if case.command == "run" else
                  ["--workers", "1", "--no-progress"]), *case.args]
        if case.command == "montecarlo" and "--runs" not in case.args:
            argv += ["--runs", "4"]
    result = CliRunner().invoke(app, argv, catch_exceptions=True)
    return result, path, out


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_exit_2_one_line(name, tmp_path, monkeypatch):
    case = CASES[name]
    try:
        result, path, out = _invoke(name, case, tmp_path, monkeypatch)
    finally:
        if (tmp_path / "out").is_dir():
            (tmp_path / "out").chmod(0o700)
    err = result.stderr
    print(f"\n{name}: {err.strip()}")
    if os.environ.get("ETSMC_CORPUS_LOG"):
        with open(os.environ["ETSMC_CORPUS_LOG"], "a", encoding="utf-8") as fh:
            fh.write(f"{name}\t{result.exit_code}\t{err.strip()}\n")
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        f"uncaught {type(result.exception).__name__}: {result.exception}"
    assert "Traceback" not in result.output
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert err.endswith("\n") and err.count("\n") == 1, f"not one line: {err!r}"
    if case.names != "none":
        named = path if case.names == "file" else out
        assert str(named) in err, f"{named} is not named: {err!r}"
    for fragment in case.expect:
        assert fragment in err, f"{fragment!r} missing from {err!r}"


def test_corpus_is_large_and_covers_every_kind_of_input():
    assert len(CASES) >= 40
    commands = {c.command for c in CASES.values()}
    assert commands == {"run", "montecarlo"}
    for prefix in ("nan_", "inf_", "string_", "bool_", "float_for_int", "unknown_", "mc_",
                   "usage_", "out_", "too_many_steps", "delay_too_long", "binary_file",
                   "non_utf8_file", "missing_file", "directory_as_scenario", "malformed_toml"):
        assert any(name.startswith(prefix) for name in CASES), prefix


@pytest.mark.parametrize("name", ["nan_float", "binary_file", "directory_as_scenario",
                                  "mc_normal_unbounded", "usage_unknown_option"])
def test_a_few_through_a_real_process(name, tmp_path):
    """The same cases through the installed entry point, as a user runs it."""
    case = CASES[name]
    path = tmp_path / f"{name}.toml"
    if name == "directory_as_scenario":
        path.mkdir()
    elif isinstance(case.text, bytes):
        path.write_bytes(case.text)
    else:
        path.write_text(case.text, encoding="utf-8")
    extra = ["--no-figures"] if case.command == "run" else ["--runs", "4", "--no-progress"]
    p = subprocess.run([sys.executable, "-m", "etsmc.cli", case.command, str(path), "--out",
                        str(tmp_path / "out"), *extra, *case.args],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.count("\n") == 1 and p.stderr.endswith("\n"), p.stderr
    assert all(fragment in p.stderr for fragment in case.expect), p.stderr


# -- Result folders, the Python APIs and the adapters -------------------------------------------
#
# A second corpus, kept apart from the scenario files above: saved runs given to `etsmc export`
# and `etsmc animate` (each defect one line naming the file and the array or key, exit 2), and
# the Python APIs (Tracker, restore, simulate, the Gymnasium environment and policy, the
# python-control systems), whose refusals are one line naming the argument.

@dataclass
class RunCase:
    """A defect made in a copy of a valid saved run: what the line names and says."""

    make: object
    """``make(folder, arrays, meta)``: write the defective ``result.npz`` / ``result.json``."""
    expect: list[str]
    command: str = "export"
    names: str = "result.npz"
    """The file the line must name (relative to the run's folder)."""


def _npz(**arrays):
    def make(d, a, m):
        np.savez(d / "result.npz", **{k: v for k, v in {**a, **arrays}.items() if v is not None})
    return make


def _json(change=None, raw=None, drop=None):
    def make(d, a, m):
        if raw is not None:
            (d / "result.json").write_bytes(raw)
            return
        meta = {k: v for k, v in {**m, **(change or {})}.items() if k != drop}
        (d / "result.json").write_text(json.dumps(meta))
    return make


def _npz_bytes(fn):
    def make(d, a, m):
        (d / "result.npz").write_bytes(fn((d / "result.npz").read_bytes(), a))
    return make


def _flip_member(raw: bytes, a) -> bytes:
    """The archive with one byte of the compressed ``q.npy`` member flipped."""
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        info = z.getinfo("q.npy")
    at = info.header_offset + 30 + len(info.filename) + len(info.extra) + 40
    return raw[:at] + bytes([raw[at] ^ 0xFF]) + raw[at + 1:]


def _npy(raw: bytes, a) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a["q"])
    return buf.getvalue()


def _second_run_bad(d, a, m):
    """A results/ folder with a valid run and one whose q is short: nothing is exported."""
    (d / "results").mkdir()
    for stem, q in (("a", a["q"]), ("b", a["q"][:-1])):
        np.savez(d / "results" / f"{stem}.npz", **{**a, "q": q})
        (d / "results" / f"{stem}.json").write_text(json.dumps(m))
    (d / "result.npz").unlink()
    (d / "result.json").unlink()


def _npz_dir(d, a, m):
    (d / "result.npz").unlink()
    (d / "result.npz").mkdir()


N = 501  # instants of the QUIET run (1 s at dt = 0.002)
RUN_CASES: dict[str, RunCase] = {
    "run_truncated_npz": RunCase(_npz_bytes(lambda raw, a: raw[:len(raw) // 2]),
                                 ["not a readable NPZ archive", "truncated or corrupted"]),
    "run_truncated_npz_animate": RunCase(_npz_bytes(lambda raw, a: raw[:len(raw) // 2]),
                                         ["not a readable NPZ archive"], command="animate"),
    "run_corrupted_member": RunCase(_npz_bytes(_flip_member),
                                    ["array 'q' unreadable", "truncated or corrupted"]),
    "run_empty_npz_file": RunCase(_npz_bytes(lambda raw, a: b""), ["empty file"]),
    "run_empty_npz_file_animate": RunCase(_npz_bytes(lambda raw, a: b""), ["empty file"],
                                          command="animate"),
    "run_empty_npz_archive": RunCase(lambda d, a, m: np.savez(d / "result.npz"),
                                     ["array 't' missing", "a run holds t, q, q_ref"]),
    "run_npy_not_npz": RunCase(_npz_bytes(_npy), ["a single NumPy array, not an NPZ archive"]),
    "run_npz_is_a_directory": RunCase(_npz_dir, ["a directory, not an NPZ archive"],
                                      command="animate"),
    "run_missing_array": RunCase(_npz(q=None), ["array 'q' missing"]),
    "run_missing_array_animate": RunCase(_npz(event=None), ["array 'event' missing"],
                                         command="animate"),
    "run_short_array": RunCase(lambda d, a, m: _npz(q=a["q"][:-1])(d, a, m),
                               [f"array 'q' must be shape ({N}, 3), got shape ({N - 1}, 3)"]),
    "run_short_array_animate": RunCase(lambda d, a, m: _npz(V=a["V"][:-1])(d, a, m),
                                       [f"array 'V' must be shape ({N}, 2)"], command="animate"),
    "run_wrong_columns": RunCase(lambda d, a, m: _npz(E=a["E"][:, :2])(d, a, m),
                                 [f"array 'E' must be shape ({N}, 3), got shape ({N}, 2)"]),
    "run_one_dimensional_pose": RunCase(lambda d, a, m: _npz(q=a["q"][:, 0])(d, a, m),
                                        [f"got shape ({N},)"], command="animate"),
    "run_string_array": RunCase(_npz(q=np.full((N, 3), "x")),
                                ["array 'q' must be numbers", "dtype <U1"]),
    "run_float_event": RunCase(lambda d, a, m: _npz(event=a["event"].astype(float))(d, a, m),
                               ["array 'event' must be booleans", "dtype float64"]),
    "run_object_array": RunCase(_npz(q=np.array([{"a": 1}] * N, dtype=object)),
                                ["array 'q' unreadable", "pickled Python objects"]),
    "run_nonfinite_time": RunCase(lambda d, a, m: _npz(t=np.where(np.arange(N) == 3, np.nan,
                                                                  a["t"]))(d, a, m),
                                  ["array 't' has 1 non-finite value(s)", "at index 3"]),
    "run_time_backwards": RunCase(lambda d, a, m: _npz(t=a["t"][::-1].copy())(d, a, m),
                                  ["array 't' must be increasing by dt = 0.002 s"],
                                  command="animate"),
    "run_corrupted_json": RunCase(_json(raw=b'{"dt": 0.01, "sta'),
                                  ["not valid JSON", "line 1"], names="result.json"),
    "run_corrupted_json_animate": RunCase(_json(raw=b'{"dt": 0.01, "sta'), ["not valid JSON"],
                                          command="animate", names="result.json"),
    "run_list_json": RunCase(_json(raw=b"[1, 2, 3]"),
                             ["expected a JSON object (a result sidecar), got an array"],
                             names="result.json"),
    "run_list_json_animate": RunCase(_json(raw=b"[1, 2, 3]"), ["got an array"],
                                     command="animate", names="result.json"),
    "run_null_json": RunCase(_json(raw=b"null"), ["got null"], names="result.json"),
    "run_non_utf8_json": RunCase(_json(raw=b'{"dt": "\xe9"}'), ["not UTF-8 text", "0xe9"],
                                 names="result.json"),
    "run_json_missing": RunCase(lambda d, a, m: (d / "result.json").unlink(),
                                ["no such file"], command="animate", names="result.json"),
    "run_other_format": RunCase(_json({"format": "etsmc.result/2"}),
                                ["key 'format' = 'etsmc.result/2'", "'etsmc.result/1'"],
                                names="result.json"),
    "run_missing_dt": RunCase(_json(drop="dt"),
                              ["key 'dt' missing", "dt, status, message, steps, config"],
                              names="result.json"),
    "run_missing_status_animate": RunCase(_json(drop="status"), ["key 'status' missing"],
                                          command="animate", names="result.json"),
    "run_string_dt": RunCase(_json({"dt": "0.002"}),
                             ["key 'dt' must be a finite number > 0 (s), got '0.002' (a string)"],
                             names="result.json"),
    "run_nan_token_dt": RunCase(lambda d, a, m: _json(raw=json.dumps({**m, "dt": math.nan})
                                                      .encode())(d, a, m),
                                ["key 'dt' must be a finite number > 0 (s), got nan"],
                                names="result.json"),
    "run_null_dt": RunCase(_json({"dt": None}), ["key 'dt' must be a finite number", "None"],
                           names="result.json"),
    "run_negative_dt": RunCase(_json({"dt": -0.01}), ["key 'dt'", "got -0.01"],
                               names="result.json"),
    "run_dt_disagrees": RunCase(_json({"dt": 0.5}), ["array 't' must be increasing by dt = 0.5 s",
                                                     "t[1] - t[0] = 0.002 s"]),
    "run_unknown_status": RunCase(_json({"status": "fine"}),
                                  ["key 'status' must be one of 'ok', 'diverged'", "'fine'"],
                                  names="result.json"),
    "run_steps_disagree": RunCase(_json({"steps": N + 5}),
                                  [f"key 'steps' = {N + 5} disagrees", f"has {N} rows"],
                                  names="result.json"),
    "run_bool_steps": RunCase(_json({"steps": True}), ["key 'steps' must be an integer",
                                                       "True (a boolean)"], names="result.json"),
    "run_config_not_object": RunCase(_json({"config": [1]}), ["key 'config' must be an object"],
                                     names="result.json"),
    "run_message_not_string": RunCase(_json({"message": 3}), ["key 'message' must be a string"],
                                      names="result.json"),
    "run_diagnostics_not_object": RunCase(_json({"diagnostics": "none"}),
                                          ["key 'diagnostics' must be an object"],
                                          names="result.json"),
    "run_one_bad_of_two": RunCase(_second_run_bad, [f"array 'q' must be shape ({N}, 3)"],
                                  names="results/b.npz"),
}


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    """A valid saved run (the QUIET scenario through etsmc.simulate): its folder, arrays, sidecar."""
    import etsmc

    folder = tmp_path_factory.mktemp("run") / "good"
    etsmc.simulate(etsmc.parse_scenario(QUIET), checks=False).save(folder)
    with np.load(folder / "result.npz") as data:
        arrays = {k: data[k] for k in data.files}
    return folder, arrays, json.loads((folder / "result.json").read_text())


@pytest.mark.parametrize("name", list(RUN_CASES))
def test_bad_result_folder_exit_2_one_line(name, saved_run, tmp_path):
    good, arrays, meta = saved_run
    case = RUN_CASES[name]
    folder = tmp_path / "run"
    shutil.copytree(good, folder)
    case.make(folder, arrays, meta)
    argv = (["export", str(folder)] if case.command == "export" else
            ["animate", str(folder), "--out", str(tmp_path / "robot.gif")])
    result = CliRunner().invoke(app, argv, catch_exceptions=True)
    err = result.stderr
    print(f"\n{name}: {err.strip()}")
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        f"uncaught {type(result.exception).__name__}: {result.exception}"
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert err.endswith("\n") and err.count("\n") == 1, f"not one line: {err!r}"
    assert str(folder / case.names) in err, f"{case.names} is not named: {err!r}"
    for fragment in case.expect:
        assert fragment in err, f"{fragment!r} missing from {err!r}"
    assert not list(tmp_path.rglob("*.csv")) and not (tmp_path / "robot.gif").exists()


def _tracker_after(steps: int = 2):
    from etsmc.online import Tracker

    tr = Tracker.from_scenario("exp1_case1")
    for k in range(steps):
        tr.step(k * 0.01, (-1.0, -1.0, 0.0))
    return tr


def _restored(**change):
    tr = _tracker_after()
    state = {**tr.state(), **change}
    return lambda: tr.restore(json.loads(json.dumps(state)))


def _vector_with(i, value):
    tr = _tracker_after()
    v = tr.state_vector()
    v[i] = value
    return lambda: tr.restore_vector(v)


def _env(steps=0, start=True, **kw):
    import etsmc
    from etsmc.interop.gym import TrackingEnv

    env = TrackingEnv(etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.05}),
                      **kw)
    if start:
        env.reset(seed=0)
    for _ in range(steps):
        env.step(np.zeros(2))
    return env


def _terminated_env():
    env = _env(start=False)
    env.reset(options={"initial_pose": (500.0, 0.0, 0.0)})  # |E| > max_error = 100 m at once
    _, _, terminated, _, _ = env.step(np.zeros(2))
    assert terminated
    return env


def _control(kind: str):
    import etsmc
    from etsmc.interop import control

    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.5})
    return control.controller(sc) if kind == "controller" else control.plant(sc)


def _reset_needed():
    from gymnasium.error import ResetNeeded

    return ResetNeeded


@dataclass
class ApiCase:
    """A bad call of a Python API: what its one line starts with and says."""

    call: object
    expect: list[str]
    raises: object = ValueError
    """The exception type, or a function returning it (an optional package's)."""
    needs: str = ""
    """An optional package the case needs (skipped without it)."""


API_CASES: dict[str, ApiCase] = {
    "api_nan_dt": ApiCase(lambda: __import__("etsmc").Tracker.from_components(math.nan),
                          ["dt: expected a finite number > 0 (s), got nan"]),
    "api_nan_max_error": ApiCase(lambda: __import__("etsmc").Tracker.from_components(
        0.01, max_error=math.nan), ["max_error: expected a number > 0 (m), got nan"]),
    "api_step_string_time": ApiCase(lambda: _tracker_after().step("0.5", (0.0, 0.0, 0.0)),
                                    ["t: expected a finite number (s), got '0.5' (a string)"]),
    "api_step_nan_pose": ApiCase(lambda: _tracker_after().step(0.5, (0.0, math.nan, 0.0)),
                                 ["pose: non-finite value nan at index 1"]),
    "api_step_bool_pose": ApiCase(lambda: _tracker_after().step(0.5, np.ones(3, bool)),
                                  ["pose: expected numbers of shape (3,), got dtype bool"]),
    "api_restore_negative_count": ApiCase(_restored(k=-1),
                                          ["state: k must be an integer in [0, 2**53], got -1"]),
    "api_restore_huge_count": ApiCase(_restored(k=10**30), ["state: k must be an integer"]),
    "api_restore_fractional_count": ApiCase(_restored(k=2.5), ["state: k must be an integer",
                                                                "got 2.5"]),
    "api_restore_nan_time": ApiCase(_restored(t_prev=math.nan),
                                    ["state: t_prev must be a finite number (s), got nan"]),
    "api_restore_time_before_first_step": ApiCase(
        lambda: _tracker_after(0).restore({**_tracker_after(0).state(), "t_prev": 1.0}),
        ["state: t_prev must be None (null) before the first step"]),
    "api_restore_integer_flag": ApiCase(_restored(pend_flag=[1]),
                                        ["state: pend_flag must be True or False, got 1"]),
    "api_restore_string_memory": ApiCase(_restored(mem=["1"] * 10),
                                         ["state: mem must be numbers of shape (10,)"]),
    "api_restore_vector_nan_count": ApiCase(_vector_with(0, math.nan),
                                            ["vec: k (element 0) must be an integer"]),
    "api_restore_vector_nan_time": ApiCase(_vector_with(1, math.nan),
                                           ["vec: t_prev (element 1) must be a finite number"]),
    "api_simulate_engine": ApiCase(lambda: __import__("etsmc").simulate("exp1_case1", "fast"),
                                   ["engine: expected one of 'compiled', 'reference'"]),
    "api_simulate_checks": ApiCase(lambda: __import__("etsmc").simulate("exp1_case1",
                                                                        checks="no"),
                                   ["checks: expected True or False, got 'no'"]),
    "api_simulate_scenario": ApiCase(lambda: __import__("etsmc").simulate(None),
                                     ["scenario: expected a Scenario", "got None"]),
    "api_env_nan_action": ApiCase(lambda: _env().step(np.array([math.nan, 0.0])),
                                  ["action: non-finite value nan at index 0 (v)"],
                                  needs="gymnasium"),
    "api_env_long_action": ApiCase(lambda: _env().step(np.zeros(3)),
                                   ["action: expected shape (2,), got shape (3,)"],
                                   needs="gymnasium"),
    "api_env_step_before_reset": ApiCase(lambda: _env(start=False).step(np.zeros(2)),
                                         ["step: no episode has started", "call reset()"],
                                         raises=_reset_needed, needs="gymnasium"),
    "api_env_step_after_truncation": ApiCase(lambda: _env(steps=5).step(np.zeros(2)),
                                             ["step: the episode was truncated after 5 steps",
                                              "call reset()"], raises=_reset_needed,
                                             needs="gymnasium"),
    "api_env_step_after_termination": ApiCase(lambda: _terminated_env().step(np.zeros(2)),
                                              ["step: the episode terminated at t = 0.01 s"],
                                              raises=_reset_needed, needs="gymnasium"),
    "api_env_render_mode": ApiCase(lambda: _env(start=False, render_mode="ansi"),
                                   ["render_mode: expected one of None, 'human', 'rgb_array'"],
                                   needs="gymnasium"),
    "api_env_human_without_display": ApiCase(lambda: _env(start=False, render_mode="human"),
                                             ["render_mode: 'human' needs a display",
                                              "'rgb_array'"], needs="gymnasium"),
    "api_env_nan_limit": ApiCase(lambda: _env(start=False, v_max=math.nan),
                                 ["v_max: expected a finite number > 0, got nan"],
                                 needs="gymnasium"),
    "api_env_options": ApiCase(lambda: _env().reset(options={"initial_pose": (0.0, math.inf,
                                                                                 0.0)}),
                               ["options: initial_pose has a non-finite value inf at index 1 "
                                "(y)"], needs="gymnasium"),
    "api_policy_nan_observation": ApiCase(
        lambda: __import__("etsmc.interop.gym").interop.gym.TrackerPolicy("exp1_case1")(
            np.r_[np.zeros(3), math.nan, np.zeros(9)]),
        ["obs: non-finite value nan at index 3 (t)"], needs="gymnasium"),
    "api_plant_nan_input": ApiCase(lambda: _control("plant").dynamics(0.0, _control("plant").x0,
                                                                      [math.nan, 0.0]),
                                   ["u: non-finite value nan at index 0 (v)"], needs="control"),
    "api_plant_short_input": ApiCase(lambda: _control("plant").dynamics(
        0.0, _control("plant").x0, [1.0]), ["u: expected shape (2,), got shape (1,)"],
        needs="control"),
    "api_plant_time_past_horizon": ApiCase(lambda: _control("plant").dynamics(
        5.0, _control("plant").x0, [1.0, 0.0]), ["t: 5 s is outside the scenario's horizon"],
        needs="control"),
    "api_plant_nan_state": ApiCase(lambda: _control("plant").output(
        0.0, [0.0, math.nan, 0.0], [1.0, 0.0]), ["x: non-finite value nan at index 1 (y)"],
        needs="control"),
    "api_controller_short_input": ApiCase(lambda: _control("controller").output(
        0.0, _control("controller").x0, [1.0, 2.0]), ["u: expected shape (3,), got shape (2,)"],
        needs="control"),
    "api_controller_nan_input": ApiCase(lambda: _control("controller").dynamics(
        0.0, _control("controller").x0, [0.0, 0.0, math.nan]),
        ["u: non-finite value nan at index 2 (theta)"], needs="control"),
}


@pytest.mark.parametrize("name", list(API_CASES))
def test_bad_python_argument_one_line(name):
    case = API_CASES[name]
    if case.needs:
        pytest.importorskip(case.needs)
    raises = case.raises if isinstance(case.raises, type) else case.raises()
    with pytest.raises(Exception) as info:
        case.call()
    message = str(info.value)
    print(f"\n{name}: {type(info.value).__name__}: {message}")
    assert isinstance(info.value, raises), f"{type(info.value).__name__}: {message}"
    assert "\n" not in message, message
    for fragment in case.expect:
        assert fragment in message, f"{fragment!r} missing from {message!r}"
    assert message.startswith(case.expect[0].split(":")[0] + ": "), message


def test_the_result_and_api_corpus_is_large():
    assert len(RUN_CASES) + len(API_CASES) >= 35
    assert {c.command for c in RUN_CASES.values()} == {"export", "animate"}
    assert {c.needs for c in API_CASES.values()} == {"", "gymnasium", "control"}


# -- Refusals of scenarios whose theory checks fail ----------------------------------------------
#
# The corpus above runs a scenario whose checks pass. These cases take the article's own gains
# (conditions of Theorems 1 and 3 violated): a refusal is still its one line, with none of the
# theory warnings of a run that never starts before it.

VIOLATED = """\
name = "violated"
[simulation]
duration = 1.0
[metrics]
steady_start = 0.5
"""


VARY_K = "[montecarlo]\n[[montecarlo.vary]]\nkey = 'controller.k'\nlow = 0.5\nhigh = 2.0\n"


def _lock_held_by_parent(folder: Path) -> None:
    """A lock in ``folder`` held by a live process (this one's parent)."""
    import socket

    folder.mkdir(parents=True, exist_ok=True)
    (folder / ".etsmc.lock").write_text(json.dumps(
        {"pid": os.getppid(), "host": socket.gethostname(), "command": "etsmc run other"}))


LOUD_CASES = {
    "mc_no_vary": (VIOLATED + "[montecarlo]\nmax_position_error = 0.01\n",
                   ["montecarlo", "--runs", "2"], ["[montecarlo] has no 'vary' entries"]),
    "run_out_under_a_file": (VIOLATED, ["run", "--out", "{file}/o"],
                             ["cannot create output directory"]),
    "mc_out_under_a_file": (VIOLATED + VARY_K, ["montecarlo", "--out", "{file}/o"],
                            ["cannot create output directory"]),
    "run_locked_folder": (VIOLATED, ["run", "--out", "{locked}"],
                          ["locked by another etsmc command", "etsmc run other"]),
    "mc_resume_locked_folder": (VIOLATED + VARY_K,
                                ["montecarlo", "--resume", "--out", "{locked}"],
                                ["locked by another etsmc command", "pid "]),
    "run_missing_model": (VIOLATED + '[plant]\nkind = "mujoco"\nmodel = "nope.xml"\n', ["run"],
                          ["plant: ", "nope.xml: MJCF file not found"]),
    "check_missing_model": (VIOLATED + '[plant]\nkind = "mujoco"\nmodel = "nope.xml"\n',
                            ["check"], ["plant: ", "nope.xml: MJCF file not found"]),
    "check_bad_csv": (VIOLATED.replace("duration = 1.0", "duration = 1.0\n[reference]\n"
                                       'kind = "csv"\nfile = "path.csv"'), ["check"],
                      ["path.csv"]),
    "quiet_and_verbose": (VIOLATED, ["run", "-q", "--verbose"], ["exclude each other"]),
}


@pytest.mark.parametrize("name", list(LOUD_CASES))
def test_refusal_comes_alone_before_any_theory_warning(name, tmp_path):
    text, args, expect = LOUD_CASES[name]
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    (tmp_path / "path.csv").write_text("t,x,y\n0,0,0\n0.1,nan,0\n")
    (tmp_path / "file").write_text("x")
    _lock_held_by_parent(tmp_path / "locked")
    command, *rest = args
    rest = [a.format(file=tmp_path / "file", locked=tmp_path / "locked") for a in rest]
    if command != "check" and "--out" not in rest:
        rest += ["--out", str(tmp_path / "out")]
    if command == "montecarlo":
        rest += ["--workers", "1", "--no-progress"]
    if command == "run":
        rest += ["--no-figures"]
    result = CliRunner().invoke(app, [command, str(path), *rest], catch_exceptions=True)
    err = result.stderr
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert err.count("\n") == 1 and err.startswith("etsmc: error: "), err
    assert all(fragment in err for fragment in expect), err
    assert (tmp_path / "locked" / ".etsmc.lock").exists()  # another's lock is left alone
    assert not (tmp_path / "out").exists()  # nothing written


def test_the_refused_cases_do_violate_conditions():
    """The cases above are meaningful: their scenario violates some of the article's conditions
    (so the old order printed warnings before the refusal)."""
    import etsmc

    assert etsmc.check(etsmc.parse_scenario(VIOLATED)).violated
