"""Every TOML example in the README and the docs is a valid scenario (the docs cannot drift
from the schema)."""

import re
from pathlib import Path

import pytest

import etsmc

ROOT = Path(__file__).parent.parent
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCKS = [(f"{path.name}:{n}", block) for path in FILES
          for n, block in enumerate(re.findall(r"```toml\n(.*?)```", path.read_text(), re.S))]


@pytest.mark.parametrize("where,block", BLOCKS, ids=[w for w, _ in BLOCKS])
def test_toml_example_is_a_valid_scenario(where, block, monkeypatch):
    if block.lstrip().startswith("[montecarlo]"):
        pytest.skip("a [montecarlo] section shown alone: it varies keys of a shipped scenario")
    if block.lstrip().startswith("# pyproject.toml"):  # a package's file: the plug-in's entry point
        import tomllib

        from etsmc.components import ENTRY_POINT_GROUP

        assert tomllib.loads(block)["project"]["entry-points"][ENTRY_POINT_GROUP]
        return
    monkeypatch.chdir(ROOT / "src" / "etsmc" / "scenarios")  # relative files of the examples
    etsmc.parse_scenario(block, source=where, base_dir=str(ROOT / "src" / "etsmc" / "scenarios"))


# --------------------------------------------------------------------------- what docstrings promise

def test_parse_scenario_builds_from_plain_data_as_the_scenario_docstring_says():
    """``Scenario``'s docstring: "Build one from plain data (tables as dicts, arrays as lists)
    with parse_scenario"; validated exactly as the same file is."""
    assert "parse_scenario" in etsmc.Scenario.__doc__
    text = ('name = "mine"\n[surface]\nxi = 0.3\n[controller]\nkind = "fsmc"\nk1 = 2\n'
            '[robot]\ninitial_pose = [-1.0, -1.0, 0.0]\n')
    data = {"name": "mine", "surface": {"xi": 0.3}, "controller": {"kind": "fsmc", "k1": 2},
            "robot": {"initial_pose": (-1.0, -1.0, 0.0)}}
    assert etsmc.parse_scenario(data) == etsmc.parse_scenario(text)
    for bad_text, bad_data in (("[surface]\nxi = 1.2\n", {"surface": {"xi": 1.2}}),
                               ("[surface]\nbogus = 1\n", {"surface": {"bogus": 1}}),
                               ('[observer]\nkappa1 = [1.0]\n', {"observer": {"kappa1": [1.0]}}),
                               ("[simulation]\ndt = '0.1'\n", {"simulation": {"dt": "0.1"}})):
        with pytest.raises(etsmc.ScenarioError) as from_text:
            etsmc.parse_scenario(bad_text, source="mine.toml")
        with pytest.raises(etsmc.ScenarioError) as from_data:
            etsmc.parse_scenario(bad_data, source="mine.toml")
        assert str(from_data.value) == str(from_text.value)
        assert str(from_data.value).startswith("mine.toml: ") and "\n" not in str(from_data.value)
    nan = {"surface": {"xi": float("nan")}}
    with pytest.raises(etsmc.ScenarioError, match=r"^mine: surface\.xi must be a finite number"):
        etsmc.parse_scenario(nan, source="mine")
    for other in (5, None, ["surface"], {(1, 2): 3}):
        with pytest.raises(etsmc.ScenarioError, match=r"^mine: ") as err:
            etsmc.parse_scenario(other, source="mine")
        assert "\n" not in str(err.value)


def test_from_components_takes_records_or_the_tables_of_their_sections():
    """``Tracker.from_components``' docstring: each component a record or the table of its
    scenario section, validated as a file's section is; a one-line error otherwise."""
    from etsmc.arguments import ArgumentError
    from etsmc.controllers import FSMCController
    from etsmc.online import Tracker
    from etsmc.references import LineReference
    from etsmc.surface import SurfaceParams
    from etsmc.triggers import Periodic

    records = Tracker.from_components(0.01, controller=FSMCController(k1=2.0),
                                      surface=SurfaceParams(xi=0.4), trigger=Periodic(period=0.05),
                                      reference=LineReference(speed=0.3))
    tables = Tracker.from_components(0.01, controller={"kind": "fsmc", "k1": 2},
                                     surface={"xi": 0.4}, trigger={"kind": "periodic",
                                                                   "period": 0.05},
                                     reference={"kind": "line", "speed": 0.3})
    assert tables.parts.fingerprint == records.parts.fingerprint
    for name in ("controller", "surface", "trigger", "reference", "observer", "sensor"):
        assert getattr(tables.parts, name) == getattr(records.parts, name), name
    q = (0.0, -0.1, 0.0)
    for k in range(5):
        a, b = tables.step(k * 0.01, q), records.step(k * 0.01, q)
        assert a == b
        q = (q[0] + 0.01 * a.v, q[1], q[2] + 0.01 * a.omega)
    refusals = {
        "controller": ({"k1": -1.0, "kind": "fsmc"}, r"controller\.k1 must satisfy k1 > 0, got -1"),
        "observer": ({"kind": "adaptive", "bogus": 1}, r"observer\.bogus is not a key of \[observer\]"),
        "surface": ({"xi": 2}, r"surface\.xi must satisfy 0 < xi < 1, got 2"),
        "trigger": ("every_step", r"trigger must be a record of \[trigger\] \(ArticleTrigger, EveryStep, "),
        "sensor": (FSMCController(), r"sensor must be a record of \[sensor\] .* got an object of "
                                     r"type FSMCController"),
    }
    for name, (value, message) in refusals.items():
        with pytest.raises(ArgumentError, match=r"^Tracker\.from_components: " + message) as err:
            Tracker.from_components(0.01, **{name: value})
        assert "\n" not in str(err.value)
