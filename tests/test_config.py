"""Scenario files: shipped scenarios load; bad input gives one-line errors naming file and key."""

import pytest

from etsmc import ScenarioError, load_scenario, parse_scenario, shipped_scenarios
from etsmc.config import Scenario


def test_shipped_scenarios_load():
    assert {"exp1_case1", "exp1_case2"} <= set(shipped_scenarios())
    sc = load_scenario("exp1_case1")
    assert sc.simulation.dt == 0.01 and sc.simulation.duration == 60.0
    assert sc.robot.initial_pose == (-1.0, -1.0, 0.0)
    assert sc.controller.beta == (3.0, 3.0) and sc.observer.kappa1 == (2.0, 2.0)


def test_defaults_equal_shipped_case1_components():
    sc = load_scenario("exp1_case1")
    default = Scenario()
    assert sc.surface == default.surface
    assert sc.observer == default.observer
    assert sc.controller == default.controller


@pytest.mark.parametrize("text, key, fragment", [
    ("[surface]\nxi = 1.5\n", "surface.xi", "less than 1"),
    ("[surface]\nxi = 0.0\n", "surface.xi", "greater than 0"),
    ("[surface]\nalpha3 = 0\n", "surface.alpha3", "greater than 0"),
    ("[simulation]\ndt = -0.01\n", "simulation.dt", "greater than 0"),
    ("[simulation]\ndt = 2.0\nduration = 1.0\n", "simulation", "must not exceed duration"),
    ("[simulation]\ndt = 'fast'\n", "simulation.dt", "valid number"),
    ("[simulation]\nintegrator = 'rk45'\n", "simulation.integrator", "'euler' or 'rk4'"),
    ("[controller]\nbogus = 1\n", "controller.bogus", "unknown key"),
    ("[nonsense]\na = 1\n", "nonsense", "unknown key"),
    ("[observer]\nkind = 'magic'\n", "observer", "unknown kind"),
    ("[observer]\nmu3 = [0.1, 1.5]\n", "observer.mu3.1", "less than 1"),
    ("[controller]\nswitching = 'sigmoid'\n", "controller.switching", "'sign'"),
])
def test_bad_values_name_key_and_range(text, key, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, source="bad.toml")
    msg = str(info.value)
    assert msg.startswith("bad.toml: ") and key in msg and fragment in msg
    assert "\n" not in msg


def test_malformed_toml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"bad.toml: malformed TOML"):
        parse_scenario("[simulation\n", source="bad.toml")
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="no shipped scenario"):
        load_scenario("nope")


def test_replace_revalidates():
    sc = load_scenario("exp1_case1")
    assert sc.replace(**{"simulation.dt": 0.001}).simulation.dt == 0.001
    with pytest.raises(ValueError, match="xi"):
        sc.replace(**{"surface.xi": 2.0})
