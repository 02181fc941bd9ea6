"""Scenario files: shipped scenarios load; bad input gives one-line errors naming file, key and
the whole allowed range; validation is strict and the same on every path."""

import math
import re

import numpy as np
import pytest
from pydantic import ValidationError

from etsmc import ScenarioError, load_scenario, parse_scenario, shipped_scenarios
from etsmc.config import BYTES_PER_STEP, MAX_STEPS, Scenario, Variation, format_validation_error
from etsmc.surface import SurfaceParams


def test_shipped_scenarios_load():
    assert {"exp1_case1", "exp1_case2"} <= set(shipped_scenarios())
    sc = load_scenario("exp1_case1")
    assert sc.simulation.dt == 0.01 and sc.simulation.duration == 60.0
    assert sc.robot.initial_pose == (-1.0, -1.0, 0.0)
    assert (sc.controller.beta1, sc.controller.beta2) == (3.0, 3.0) and sc.observer.kappa1 == (2.0, 2.0)
    for name in shipped_scenarios():
        assert load_scenario(name).name == name


def test_defaults_equal_shipped_case1_components():
    sc = load_scenario("exp1_case1")
    default = Scenario()
    assert sc.surface == default.surface
    assert sc.observer == default.observer
    assert sc.controller == default.controller


def test_component_tables_without_kind_get_the_article_components():
    sc = parse_scenario("[controller]\nk = 2\n[observer]\nmu1 = [5, 5]\n[trigger]\n")
    assert (sc.controller.kind, sc.observer.kind, sc.trigger.kind) == \
        ("proposed", "adaptive", "every_step")
    assert sc.controller.k == 2.0 and sc.observer.mu1 == (5.0, 5.0)


def test_ints_for_floats_and_arrays_for_tuples_are_accepted():
    sc = parse_scenario("[simulation]\ndt = 1\nduration = 10\n[robot]\ninitial_pose = [1, 2, 3]\n"
                        "[observer]\nkappa1 = [4, 5]\n")
    assert sc.simulation.dt == 1.0 and isinstance(sc.simulation.dt, float)
    assert sc.robot.initial_pose == (1.0, 2.0, 3.0)
    assert sc.observer.kappa1 == (4.0, 5.0)


@pytest.mark.parametrize("text, expected", [
    ("[surface]\nxi = 1.2\n", "surface.xi must satisfy 0 < xi < 1, got 1.2"),
    ("[surface]\nxi = 0.0\n", "surface.xi must satisfy 0 < xi < 1, got 0"),
    ("[surface]\nalpha3 = 0\n", "surface.alpha3 must satisfy alpha3 > 0, got 0"),
    ("[simulation]\ndt = -0.01\n", "simulation.dt must satisfy dt > 0, got -0.01"),
    ("[simulation]\ndt = 2.0\nduration = 1.0\n",
     "simulation.dt must satisfy 0 < dt <= duration = 1, got 2"),
    ("[channel]\nloss = 1.5\n", "channel.loss must satisfy 0 <= loss <= 1, got 1.5"),
    ("[observer]\nmu3 = [0.1, 1.5]\n", "observer.mu3.1 must satisfy 0 < mu3 < 1, got 1.5"),
    ("[observer]\nkind = 'do2'\na = 0.4\n", "observer.a must satisfy 0.5 < a < 1, got 0.4"),
    ("[controller]\nkind = 'fsmc'\nk1 = -1\n", "controller.k1 must satisfy k1 > 0, got -1"),
    ("[trigger]\nkind = 'article'\ndelta = 0\n", "trigger.delta must satisfy delta > 0, got 0"),
    ("[metrics]\nsettle_fraction = 1\n",
     "metrics.settle_fraction must satisfy 0 < settle_fraction < 1, got 1"),
    # strict types
    ("[simulation]\ndt = 'fast'\n", "simulation.dt must be a number satisfying dt > 0, "
                                    "got 'fast' (a string)"),
    ("[surface]\nxi = '0.5'\n", "surface.xi must be a number satisfying 0 < xi < 1, "
                                "got '0.5' (a string)"),
    ("[surface]\nxi = true\n", "surface.xi must be a number satisfying 0 < xi < 1, "
                               "got true (a boolean)"),
    ("[channel]\ndelay_steps = 1.5\n", "channel.delay_steps must be an integer satisfying "
                                       "delay_steps >= 0, got 1.5"),
    ("[channel]\nseed = 1.0\n", "channel.seed must be an integer satisfying seed >= 0, got 1.0"),
    ("name = 3\n", "name must be a string, got 3"),
    # NaN and infinity, wherever a number goes
    ("[surface]\nxi = nan\n", "surface.xi must be a finite number satisfying 0 < xi < 1, got nan"),
    ("[simulation]\nmax_error = inf\n", "simulation.max_error must be a finite number "
                                        "satisfying max_error > 0, got inf"),
    ("[robot]\ninitial_pose = [0, -inf, 0]\n",
     "robot.initial_pose.1 must be a finite number, got -inf"),
    ("[disturbance.d1]\nsinusoids = [{amplitude = nan, frequency = 1}]\n",
     "disturbance.d1.sinusoids.0.amplitude must be a finite number, got nan"),
    # shapes, names, kinds
    ("[simulation]\nintegrator = 'rk45'\n",
     "simulation.integrator must be one of 'euler', 'rk4', got 'rk45' (a string)"),
    ("[controller]\nswitching = 'sigmoid'\n", "controller.switching must be one of 'sign', "),
    ("[controller]\nbogus = 1\n", "controller.bogus is not a key of [controller]; allowed: kind, "
                                  "beta1, beta2, k, k_s"),
    ("[nonsense]\na = 1\n", "nonsense is not a key of a scenario; allowed: name, description"),
    ("[observer]\nkind = 'magic'\n",
     "observer.kind must be one of 'adaptive', 'do1', 'do2', 'none', got 'magic' (a string)"),
    ("[robot]\ninitial_pose = [1, 2]\n", "robot.initial_pose must be an array of 3 numbers, "
                                         "got [1, 2]"),
    ("[robot]\ninitial_pose = [1, 2, 3, 4]\n", "robot.initial_pose must be an array of 3 numbers"),
    ("simulation = 3\n", "simulation must be a table, got 3"),
    ("[disturbance.d1]\nsinusoids = [{amplitude = 1}]\n",
     "disturbance.d1.sinusoids.0.frequency is required"),
])
def test_bad_values_name_key_and_range(text, expected):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, source="bad.toml")
    msg = str(info.value)
    assert msg.startswith(f"bad.toml: {expected}"), msg
    assert "\n" not in msg


def test_several_problems_one_line():
    with pytest.raises(ScenarioError) as info:
        parse_scenario("[surface]\nxi = 2\nlam = -1\n", source="bad.toml")
    msg = str(info.value)
    assert "surface.xi must satisfy 0 < xi < 1" in msg and "surface.lam must satisfy lam > 0" \
        in msg and "; " in msg and "\n" not in msg


def test_step_limit_states_the_memory_a_run_would_need():
    text = "[simulation]\ndt = 1e-6\nduration = 60\n"  # 6e7 steps
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, source="long.toml")
    msg = str(info.value)
    gb = 6e7 * BYTES_PER_STEP / 1e9
    assert msg.startswith("long.toml: simulation: duration / dt = 60 / 1e-06 = 6e+07 steps "
                          f"exceeds the limit of {MAX_STEPS:,} steps")
    assert f"about {gb:.3g} GB of memory" in msg
    # the limit itself is allowed
    ok = parse_scenario(f"[simulation]\ndt = 1e-6\nduration = {MAX_STEPS * 1e-6}\n")
    assert ok.simulation.n_steps == MAX_STEPS


def test_delay_at_most_the_number_of_steps():
    text = "[simulation]\ndt = 0.01\nduration = 1\n[channel]\ndelay_steps = {}\n"
    assert parse_scenario(text.format(100)).channel.delay_steps == 100
    with pytest.raises(ScenarioError, match=r"channel.delay_steps must satisfy 0 <= delay_steps "
                                            r"<= 100 \(the number of steps"):
        parse_scenario(text.format(101))


def test_files_binary_non_utf8_directory_empty(tmp_path):
    cases = {
        "bin.toml": (b"\x89PNG\r\n\x1a\n\x00\x00\x00", "a binary file, not TOML text"),
        "latin.toml": ("name = 'caf\xe9'\n".encode("latin-1"),
                       "not UTF-8 text (byte 0xe9 at line 1, column 12)"),
    }
    for name, (raw, fragment) in cases.items():
        (tmp_path / name).write_bytes(raw)
        with pytest.raises(ScenarioError) as info:
            load_scenario(tmp_path / name)
        assert str(info.value) == f"{tmp_path / name}: {fragment}" or \
            str(info.value).startswith(f"{tmp_path / name}: {fragment}")
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbfname = 'bom'\n")
    assert load_scenario(tmp_path / "bom.toml").name == "bom"
    with pytest.raises(ScenarioError, match="is a directory, not a scenario file"):
        load_scenario(tmp_path)
    for empty in ("", "   "):
        with pytest.raises(ScenarioError, match="empty scenario path"):
            load_scenario(empty)


def test_malformed_toml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"bad.toml: malformed TOML"):
        parse_scenario("[simulation\n", source="bad.toml")
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="no shipped scenario"):
        load_scenario("nope")


def test_replace_revalidates_with_the_same_messages():
    sc = load_scenario("exp1_case1")
    assert sc.replace(**{"simulation.dt": 0.001}).simulation.dt == 0.001
    assert sc.replace(**{"robot.initial_pose.1": 5}).robot.initial_pose == (-1.0, 5.0, 0.0)
    assert sc.replace(**{"robot.initial_pose": np.array([1, 2, 3])}).robot.initial_pose == \
        (1.0, 2.0, 3.0)
    assert sc.replace(surface=SurfaceParams(xi=0.3)).surface.xi == 0.3
    cases = {
        "surface.xi": (2.0, "surface.xi must satisfy 0 < xi < 1, got 2"),
        "simulation.dt": ("0.1", "simulation.dt must be a number satisfying dt > 0, got '0.1'"),
        "controller.k": (math.nan, "controller.k must be a finite number satisfying k > 0"),
        "controller.nope": (1, "controller.nope is not a key of [controller]"),
        "nope.x": (1, "nope is not a key of a scenario"),
        "simulation.dt.x": (1, "simulation.dt.x: simulation.dt is 0.01, not a table"),
        "disturbance.d1.sinusoids.5.amplitude": (1, "disturbance.d1.sinusoids is an array of 1"),
        "surface": ("foo", "surface must be a table, got 'foo'"),
    }
    for path, (value, fragment) in cases.items():
        with pytest.raises(ScenarioError) as info:
            sc.replace(**{path: value})
        assert str(info.value).startswith("exp1_case1.replace: ") and fragment in str(info.value)


def test_every_entry_validates_the_same_way():
    sc = load_scenario("exp1_case1")
    with pytest.raises(ScenarioError, match=r"surface\.xi must satisfy 0 < xi < 1, got 3"):
        sc.model_copy(update={"surface": {"xi": 3}})
    for build in (lambda: Scenario.model_validate({"surface": {"xi": "0.5"}}),
                  lambda: Scenario.model_construct(surface={"xi": "0.5"})):
        with pytest.raises(ValidationError) as info:
            build()
        assert format_validation_error(info.value) == \
            "surface.xi must be a number satisfying 0 < xi < 1, got '0.5' (a string)"
    # plain data with arrays validates as a file does (Monte Carlo builds runs this way)
    assert Scenario.model_validate({"robot": {"initial_pose": [1, 2, 3]}}).robot.initial_pose \
        == (1.0, 2.0, 3.0)
    assert Scenario.model_validate(sc) == sc
    with pytest.raises(ValidationError):
        SurfaceParams(xi="0.5")
    with pytest.raises(ValidationError):
        SurfaceParams(xi=math.inf)


def test_normal_variation_truncation():
    v = Variation(key="surface.xi", dist="normal", mean=0.5, std=0.2, low=0.1, high=0.9)
    assert v.support(0.5) == (0.1, 0.9)
    draws = [v.truncated_normal(u) for u in np.linspace(0.0, 0.999999, 101)]
    assert min(draws) >= 0.1 and max(draws) <= 0.9 and np.all(np.diff(draws) > 0)
    assert v.truncated_normal(0.5) == pytest.approx(0.5)  # symmetric truncation: the mean
    assert Variation(key="x", dist="normal").support(1.0) == (-math.inf, math.inf)
    assert Variation(key="x", low=2, high=3, mode="scale").support(-1.0) == (-3.0, -2.0)
    with pytest.raises(ValidationError, match="almost none of its mass"):
        Variation(key="x", dist="normal", mean=0.0, std=0.01, low=5.0, high=6.0)


def test_a_key_of_another_kind_names_that_kind():
    from etsmc.config import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError, match=r"actuator\.wheel_speed_max is not a key of \[actuator\]"
                       r".*it is a key of \[actuator\] kind = 'limited'"):
        parse_scenario("[actuator]\nwheel_speed_max = 30.0\n")
    with pytest.raises(ScenarioError, match=r"kind = 'line' or 'polyline' or 'waypoints'"):
        parse_scenario("[reference]\nspeed = 0.5\n")


def test_a_fault_after_the_run_is_refused():
    from etsmc.config import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError, match=r"actuator\.faults\.0\.start must satisfy start < "
                                            r"duration = 40 .*got 99"):
        parse_scenario('[simulation]\nduration = 40.0\n[actuator]\nkind = "limited"\n'
                       'faults = [ { kind = "stuck", wheel = "left", start = 99.0 } ]\n')


# --------------------------------------------------------------------------- one name per idea

OLDER = [  # (older scenario text, current key, value read back)
    ("[controller]\nbeta = [4, 5]\n", ("controller", "beta1"), 4.0),
    ("[controller]\nbeta = [4, 5]\n", ("controller", "beta2"), 5.0),
    ("[controller]\nbeta = 6\n", ("controller", "beta2"), 6.0),
    ("[controller]\nlambda_s = 0.2\n", ("controller", "lam_s"), 0.2),
    ("[controller]\nkind = 'proposed_et'\nlambda_s = 0.3\n", ("controller", "lam_s"), 0.3),
    ("[observer]\nkind = 'do1'\nlambda1 = 3\n", ("observer", "lam1"), 3.0),
    ("[observer]\nkind = 'do1'\nlambda2 = 4\n", ("observer", "lam2"), 4.0),
]


@pytest.mark.parametrize("text, key, value", OLDER)
def test_an_older_key_name_warns_and_sets_the_current_one(text, key, value):
    with pytest.warns(FutureWarning, match="older name of"):
        sc = parse_scenario(text)
    assert getattr(getattr(sc, key[0]), key[1]) == value


def test_every_path_takes_an_older_name_alike():
    """A file, replace, a Monte Carlo variation and a tuned key: the same current keys."""
    from etsmc.tuning.scenario import current_spec
    from etsmc.tuning.spec import parse_tune

    sc = load_scenario("exp1_case1")
    with pytest.warns(FutureWarning, match=r"controller\.beta is the older name"):
        a = sc.replace(**{"controller.beta": [4.0, 5.0]})
    assert (a.controller.beta1, a.controller.beta2) == (4.0, 5.0)
    with pytest.warns(FutureWarning, match=r"controller\.beta\.1 is the older name of "
                                           r"controller\.beta2"):
        b = sc.replace(**{"controller.beta.1": 7.0})
    assert (b.controller.beta1, b.controller.beta2) == (3.0, 7.0)
    with pytest.warns(FutureWarning):
        c = sc.replace(**{"controller.beta": 2.5, "controller.lambda_s": 0.1})
    assert (c.controller.beta1, c.controller.beta2, c.controller.lam_s) == (2.5, 2.5, 0.1)
    with pytest.warns(FutureWarning):
        d = parse_scenario("[montecarlo]\n[[montecarlo.vary]]\nkey = 'controller.beta.0'\n"
                           "low = 1\nhigh = 2\n")
    assert d.montecarlo.vary[0].key == "controller.beta1"
    with pytest.raises(ScenarioError, match="vary each on its own"), \
            pytest.warns(FutureWarning):
        parse_scenario("[montecarlo]\n[[montecarlo.vary]]\nkey = 'controller.beta'\n")
    spec = parse_tune({"param": [{"key": "controller.beta", "low": 1.0, "high": 2.0}],
                       "objective": [{"metric": "energy"}]}, "t.toml")
    with pytest.warns(FutureWarning):
        p = current_spec(spec, sc).param[0]
    assert (p.key, p.same) == ("controller.beta1", ["controller.beta2"])


def test_replace_takes_one_number_for_a_pair_as_tuning_does():
    sc = load_scenario("exp1_case1")
    assert sc.replace(**{"observer.kappa1": 3.0}).observer.kappa1 == (3.0, 3.0)
    assert sc.replace(**{"observer.kappa1.1": 4.0}).observer.kappa1 == (2.0, 4.0)
    with pytest.raises(ScenarioError, match=r"observer\.kappa1"):
        sc.replace(**{"observer.kappa1": -1.0})


def test_no_record_keeps_two_spellings_of_lambda():
    """lambda is ``lam`` in every key (``lambda`` is a Python keyword); the spelled-out
    ``lambda...`` survives only as an older name."""
    import dataclasses

    from etsmc import components

    for role in components.ROLES:
        for kind, cls in components.kinds(role).items():
            names = [f.name for f in dataclasses.fields(cls)]
            assert not [n for n in names if n.startswith("lambda")], (role, kind, names)


def test_an_empty_scenario_file_is_refused(tmp_path):
    """A file that sets no key (0 bytes, comments, blank lines, a byte-order mark) is refused in
    one line rather than run as the default scenario; from the command line, exit 2."""
    from helpers import cli

    for i, raw in enumerate((b"", b"\n  \n", b"# a comment\n\n# another\n", b"\xef\xbb\xbf")):
        path = tmp_path / f"empty{i}.toml"
        path.write_bytes(raw)
        with pytest.raises(ScenarioError) as info:
            load_scenario(path)
        assert str(info.value).startswith(f"{path}: empty scenario file: it sets no key")
        p = cli("run", str(path), "--out", str(tmp_path / "out"), "--no-figures")
        assert (p.returncode, p.stdout) == (2, "")
        assert p.stderr == f"etsmc: error: {info.value}\n"
    assert not (tmp_path / "out").exists()
    (tmp_path / "named.toml").write_text("# just a name\nname = 'mine'\n")
    assert load_scenario(tmp_path / "named.toml").name == "mine"


@pytest.mark.parametrize(("value", "expected"), [
    ("-1", "sensor.noise_std must be an array of 3 numbers, got -1"),
    ("[-1]", "sensor.noise_std.0 must satisfy noise_std >= 0, got -1; sensor.noise_std must be an "
             "array of 3 numbers, got [-1]"),
    ("[0.1, -1, 0]", "sensor.noise_std.1 must satisfy noise_std >= 0, got -1")])
def test_a_negative_noise_std_is_said_once(value, expected):
    text = f'[sensor]\nkind = "noisy"\nnoise_std = {value}\n'
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, source="n.toml")
    assert str(info.value) == f"n.toml: {expected}"


def test_an_older_name_in_a_file_is_said_with_the_file(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text("[controller]\nlambda_s = 0.1\n")
    with pytest.warns(FutureWarning, match=rf"^{re.escape(str(path))}: controller\.lambda_s is "
                                           r"the older name of controller\.lam_s"):
        assert load_scenario(path).controller.lam_s == 0.1


@pytest.mark.parametrize("kind", [[1], {"a": 1}, 3, True])
def test_a_kind_of_the_wrong_type_is_one_line(kind):
    """The older-name lookup reads a section's kind before validation: a kind that is no
    string (unhashable, even) is validation's to refuse, in one line."""
    with pytest.raises(ScenarioError, match=r"controller\.kind"):
        parse_scenario({"controller": {"kind": kind}})
