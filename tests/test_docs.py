"""The documentation site: the equation index resolves, the scenario reference covers the
schema, and ``mkdocs build --strict`` passes where MkDocs is installed."""

import importlib
import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ARTICLE = ROOT.parent / "shared" / "paper" / "article.md"


def _gen():
    spec = importlib.util.spec_from_file_location("gen_pages", ROOT / "docs" / "gen_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _resolve(qualname: str):
    parts = qualname.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(qualname)


def test_ranges_are_expanded():
    gen = _gen()
    assert gen.equations_in("Eqs. (3.1)-(3.4) and (2.11)") == ["3.1", "3.2", "3.3", "3.4", "2.11"]
    assert gen.equations_in("(3.43)-(3.44), (4.5)") == ["3.43", "3.44", "4.5"]
    assert gen.equations_in("no equation (see 3.1)") == []


def test_equation_index_resolves_and_cites_its_numbers():
    gen = _gen()
    index = gen.equation_index()
    for number in ("2.1", "2.2", "3.1", "3.5", "3.22", "3.23", "3.29", "3.42", "3.43", "3.44",
                   "3.45", "3.49", "4.1", "4.5"):
        assert number in index, f"({number}) has no implementation in the index"
    for number, names in index.items():
        for name in names:
            obj = _resolve(name)
            doc = gen._doc(obj)
            assert number in gen.equations_in(doc), (number, name)
    if ARTICLE.is_file():
        numbers = set(re.findall(r"\((\d\.\d{1,2})\)", ARTICLE.read_text()))
        stray = sorted(set(index) - numbers, key=gen._key)
        assert not stray, f"indexed numbers that are not equations of the article: {stray}"
    page = gen.equation_page()
    assert "| (3.29) |" in page and "[etsmc.controllers.proposed.ProposedController]" in page


def test_scenario_reference_covers_every_section_and_kind():
    from etsmc.config import Scenario

    page = _gen().scenario_page()
    schema = Scenario.model_json_schema()
    for section, prop in schema["properties"].items():
        if "$ref" in prop or "oneOf" in prop:
            assert f"## `[{section}]`" in page, section
        for ref in prop.get("oneOf", []):
            kind = schema["$defs"][ref["$ref"].rsplit("/", 1)[-1]]["properties"]["kind"]["const"]
            assert f'`kind = "{kind}"`' in page, (section, kind)
    assert "| `dt` | number | `0.01` | > 0 |" in page


def test_readme_links_the_site_pages():
    readme = (ROOT / "README.md").read_text()
    for page in re.findall(r"\]\((docs/[^)#]+)\)", readme):
        assert (ROOT / page).is_file(), page
    for page in ("docs/getting-started.md", "docs/outputs.md", "docs/tutorials/own-path.md"):
        assert f"]({page})" in readme, page


@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None
                    or importlib.util.find_spec("mkdocstrings") is None,
                    reason="mkdocs and mkdocstrings not installed (pip install '.[docs]')")
@pytest.mark.slow
def test_mkdocs_build_strict(tmp_path):
    exe = shutil.which("mkdocs", path=str(Path(sys.executable).parent)) or "mkdocs"
    p = subprocess.run([exe, "build", "--strict", "--site-dir", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    site = tmp_path / "site"
    for page in ("index.html", "scenarios/index.html", "equations/index.html",
                 "api/index.html", "tutorials/own-path/index.html", "changelog/index.html"):
        assert (site / page).is_file(), page
    equations = (site / "equations" / "index.html").read_text()
    assert 'href="../api/#etsmc.surface.sliding_variable"' in equations
    assert "Unreleased" in (site / "changelog" / "index.html").read_text()
