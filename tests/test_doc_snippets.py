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
    monkeypatch.chdir(ROOT / "src" / "etsmc" / "scenarios")  # relative files of the examples
    etsmc.parse_scenario(block, source=where, base_dir=str(ROOT / "src" / "etsmc" / "scenarios"))
