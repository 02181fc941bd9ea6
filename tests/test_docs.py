"""The documentation site: the equation index resolves, the scenario reference covers the
schema, every page is in the navigation, the API reference has a page per module and turns the
docstrings' Sphinx roles into cross-references, and ``mkdocs build --strict`` passes where MkDocs
is installed."""

import importlib
import importlib.util
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ARTICLE = ROOT.parent / "shared" / "paper" / "article.md"
LITERAL_ROLE = re.compile(r":(?:py:)?(?:func|class|mod|data|meth|attr|obj|exc|const):")
"""A Sphinx role left as text (``:func:`` followed by the target, in a page or a docstring)."""


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "docs" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _gen():
    return _load("gen_pages")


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
    assert 'href="../api/etsmc.surface/#etsmc.surface.sliding_variable"' in equations
    assert "Unreleased" in (site / "changelog" / "index.html").read_text()
    # One page per module, none of them the 1.4 MB page that held every module.
    gen = _gen()
    for path in gen.api_files():
        page = site / Path(path).with_suffix("") / "index.html"
        assert page.is_file(), path
        assert page.stat().st_size < 500_000, (path, page.stat().st_size)
    # No Sphinx role left as text anywhere: each became a link or code.
    literal = {str(p.relative_to(site)): len(LITERAL_ROLE.findall(p.read_text()))
               for p in site.rglob("*.html")}
    assert not {p: n for p, n in literal.items() if n}, literal
    config = (site / "api" / "etsmc.config" / "index.html").read_text()
    assert 'href="#etsmc.config.parse_scenario"><code>parse_scenario</code></a>' in config
    adaptive = (site / "api" / "etsmc.observers.adaptive" / "index.html").read_text()
    assert 'href="../../article-notes/#item-6"' in adaptive
    assert 'href="../article-notes/#item-5"' in (site / "reproduction" / "index.html").read_text()


# --------------------------------------------------------------------------- navigation

def _nav_pages(nav) -> list[str]:
    """Every page of a MkDocs ``nav`` (nested lists of ``{title: page or list}``)."""
    out = []
    for item in nav:
        value = next(iter(item.values())) if isinstance(item, dict) else item
        if isinstance(value, list):
            out += _nav_pages(value)
        elif not re.match(r"^[a-z]+://", value):
            out.append(value)
    return out


def _mkdocs_config() -> dict:
    import yaml

    class Loader(yaml.SafeLoader):
        """mkdocs.yml may hold Python tags (``!!python/name:``): read them as nothing."""

    Loader.add_multi_constructor("", lambda loader, suffix, node: None)
    return yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=Loader)


def test_every_page_is_in_the_navigation_once():
    gen = _gen()
    config = gen.on_config(_mkdocs_config())
    nav = _nav_pages(config["nav"])
    assert len(nav) == len(set(nav)), sorted(p for p in nav if nav.count(p) > 1)
    sources = {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md")}
    generated = set(gen.PAGES) | set(gen.api_files())
    assert not generated & sources, "a generated page would overwrite a file"
    assert set(nav) == sources | generated, (sorted((sources | generated) - set(nav)),
                                             sorted(set(nav) - sources - generated))
    # MkDocs itself refuses a page left out (strict), and links to missing pages or anchors.
    assert config["strict"] is True
    for key in ("omitted_files", "not_found", "anchors", "unrecognized_links"):
        assert config["validation"][key] == "warn", key


def test_api_reference_has_a_page_per_module_in_the_navigation():
    import etsmc

    gen = _gen()
    modules = {m.name for m in __import__("pkgutil").walk_packages(etsmc.__path__, "etsmc.")}
    public = {"etsmc"} | {m for m in modules if not any(p.startswith("_") for p in m.split("."))}
    assert {name for name, _ in gen.api_modules()} == public
    pages = gen.api_files()
    assert "api.md" in pages and "api/etsmc.config.md" in pages and "api/etsmc.index.md" in pages
    assert "api/etsmc.md" in pages and "api/etsmc.controllers.fsmc.md" in pages
    assert pages["api/etsmc.controllers.fsmc.md"]().startswith("::: etsmc.controllers.fsmc\n")
    section = next(item["API reference"] for item in gen.on_config(_mkdocs_config())["nav"]
                   if isinstance(item, dict) and "API reference" in item)
    assert set(_nav_pages(section)) == set(pages)
    controllers = next(item["etsmc.controllers"] for item in section
                       if "etsmc.controllers" in item)
    assert controllers[0] == {"etsmc.controllers": "api/etsmc.controllers.md"}
    assert {"etsmc.controllers.fsmc": "api/etsmc.controllers.fsmc.md"} in controllers
    overview = pages["api.md"]()
    assert "| [`etsmc.config`](api/etsmc.config.md) | Scenario files: " in overview
    assert not LITERAL_ROLE.search(overview)


# --------------------------------------------------------------------------- cross-references

def test_roles_become_cross_references_or_code():
    refs = _load("api_refs")
    known = {"Scenario": "etsmc.config.Scenario", "etsmc.result.Result": "etsmc.result.Result",
             "Tracker.step": "etsmc.online.Tracker.step", "simulate": "etsmc.simulate.simulate"}
    seen = []

    def resolve(target):
        seen.append(target)
        return known.get(target)

    text = (":class:`Scenario`, :class:`~etsmc.result.Result`, :meth:`Tracker.step`, "
            ":func:`simulate()`, :py:func:`simulate`, :func:`the run <simulate>`, "
            ":class:`ValueError`, :data:`!MAX_STEPS`, :mod:`.result`; see article notes, item 5.")
    assert refs.convert(text, resolve) == (
        "[`Scenario`][etsmc.config.Scenario], [`Result`][etsmc.result.Result], "
        "[`Tracker.step`][etsmc.online.Tracker.step], [`simulate()`][etsmc.simulate.simulate], "
        "[`simulate`][etsmc.simulate.simulate], [`the run`][etsmc.simulate.simulate], "
        "`ValueError`, `MAX_STEPS`, `.result`; see [article notes, item 5][item-5].")
    assert "MAX_STEPS" not in seen and "result" in seen  # "!" is never looked up
    assert refs.convert("``x`` and sat(x), no role", resolve) == "``x`` and sat(x), no role"
    assert refs.has_page("etsmc.controllers.fc") and not refs.has_page("etsmc._kernel")


def _griffe_load(root: Path, package: str):
    import griffe

    refs = _load("api_refs")
    loaded = griffe.load(package, search_paths=[str(root)],
                         extensions=griffe.load_extensions(refs.RolesExtension()))
    return refs, loaded


def test_extension_resolves_roles_in_the_scope_of_each_docstring(tmp_path):
    pkg = tmp_path / "toy"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent('''
        """Toy package: :class:`Model` (exported), :mod:`toy.core`, :func:`toy.core.helper`."""
        from toy.core import Model, helper
        __all__ = ["Model"]
        '''))
    (pkg / "_private.py").write_text('"""Private: :func:`hidden`."""\ndef hidden():\n    """Hidden."""\n')
    (pkg / "core.py").write_text(textwrap.dedent('''
        """Core: :class:`Model`, :meth:`Model.run`, :data:`LIMIT`, :data:`UNDOCUMENTED`,
        :func:`_secret`, :func:`toy._private.hidden`, :class:`numpy.ndarray`, :func:`nowhere`."""
        import numpy

        LIMIT = 3
        """A documented constant."""
        UNDOCUMENTED = 4


        def helper():
            """Helper; calls :meth:`Model.run` and :func:`_secret`."""


        def _secret():
            """Private."""


        class Model:
            """A model: :meth:`run`, :attr:`size`, :func:`helper`, :class:`ValueError`."""

            size: int = 1
            """Its size."""

            def run(self):
                """Run: :meth:`run` again, :class:`Model`, :attr:`size`, article notes, item 2."""
        '''))
    refs, toy = _griffe_load(tmp_path, "toy")
    anchors = refs.anchors(toy)
    assert {"toy", "toy.core", "toy.core.Model", "toy.core.Model.run", "toy.core.Model.size",
            "toy.core.LIMIT", "toy.core.helper", "toy.Model"} <= anchors
    assert not {"toy.core.UNDOCUMENTED", "toy.core._secret", "toy._private",
                "toy._private.hidden", "toy.helper"} & anchors
    assert toy.docstring.value == (
        "Toy package: [`Model`][toy.core.Model] (exported), [`toy.core`][toy.core], "
        "[`toy.core.helper`][toy.core.helper].")
    assert toy["core"].docstring.value == (
        "Core: [`Model`][toy.core.Model], [`Model.run`][toy.core.Model.run], "
        "[`LIMIT`][toy.core.LIMIT], `UNDOCUMENTED`,\n`_secret`, `toy._private.hidden`, "
        "`numpy.ndarray`, `nowhere`.")
    assert toy["core.helper"].docstring.value == (
        "Helper; calls [`Model.run`][toy.core.Model.run] and `_secret`.")
    assert toy["core.Model"].docstring.value == (
        "A model: [`run`][toy.core.Model.run], [`size`][toy.core.Model.size], "
        "[`helper`][toy.core.helper], `ValueError`.")
    assert toy["core.Model.run"].docstring.value == (
        "Run: [`run`][toy.core.Model.run] again, [`Model`][toy.core.Model], "
        "[`size`][toy.core.Model.size], [article notes, item 2][item-2].")


def test_every_role_of_etsmc_becomes_a_link_with_an_anchor_or_code():
    refs, etsmc = _griffe_load(ROOT / "src", "etsmc")
    anchors = refs.anchors(etsmc)
    links = 0
    for obj in refs.objects(etsmc):
        text = obj.docstring.value if obj.docstring else ""
        assert not LITERAL_ROLE.search(text), (obj.path, LITERAL_ROLE.search(text))
        for identifier in re.findall(r"\]\[([^\]]+)\]", text):
            assert identifier in anchors or re.fullmatch(r"item-\d+", identifier), \
                (obj.path, identifier)
            links += 1
    assert links > 300  # most roles of the package name a documented object of it
