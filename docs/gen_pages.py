"""Generated pages of the documentation site, built by MkDocs through this hook (``hooks:`` in
``mkdocs.yml``) so that they never go stale:

- ``scenarios.md``: every key of a scenario file, from ``etsmc.config.Scenario``'s JSON Schema;
- ``equations.md``: each article equation number -> the code that implements it, from the
  docstrings (a docstring that cites ``(3.29)`` or ``Eqs. (3.1)-(3.4)`` implements them);
- the API reference: ``api.md`` (every module and its summary) and one page per module
  (``api/etsmc.config.md``, ...), listed in the navigation
  under "API reference" (:func:`on_config`). Its cross-references are made by ``api_refs.py``.

``python docs/gen_pages.py DIR`` writes every page into DIR (to read them without MkDocs).
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import json
import pkgutil
import re
import sys
from collections.abc import Callable, Iterator
from pathlib import Path


def _sibling(name: str):
    """The module ``docs/<name>.py``, loaded by path: MkDocs loads this hook by path too, with
    ``docs/`` on ``sys.path`` only while it runs the file."""
    spec = importlib.util.spec_from_file_location(f"etsmc_docs_{name}",
                                                  Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


api_refs = _sibling("api_refs")

EQUATION = re.compile(r"\((\d)\.(\d{1,2})\)(?:\s*[-\u2013]\s*\((\d)\.(\d{1,2})\))?")
"""``(3.29)`` or a range ``(3.1)-(3.4)``."""


def _key(number: str) -> tuple[int, int]:
    chapter, eq = number.split(".")
    return int(chapter), int(eq)


def equations_in(text: str) -> list[str]:
    """Equation numbers cited in ``text``, ranges expanded: ``"(3.1)-(3.3)"`` -> 3.1, 3.2, 3.3."""
    out = []
    for m in EQUATION.finditer(text or ""):
        c1, e1, c2, e2 = m.groups()
        if c2 is not None and c2 == c1 and int(e2) >= int(e1) and int(e2) - int(e1) <= 10:
            out += [f"{c1}.{e}" for e in range(int(e1), int(e2) + 1)]
        else:
            out.append(f"{c1}.{e1}")
            if c2 is not None:
                out.append(f"{c2}.{e2}")
    return list(dict.fromkeys(out))


def documented_objects() -> Iterator[tuple[str, object]]:
    """``(qualified name, object)`` of every module, class, function and method of etsmc
    (modules that cannot be imported, such as an optional plant without its package, are
    skipped)."""
    import etsmc

    names = ["etsmc"] + [m.name for m in pkgutil.walk_packages(etsmc.__path__, "etsmc.")]
    for name in sorted(names):
        try:
            module = importlib.import_module(name)
        except Exception:  # an optional dependency missing: that module is not indexed
            continue
        yield name, module
        for attr, obj in sorted(vars(module).items()):
            if attr.startswith("_") or getattr(obj, "__module__", None) != name:
                continue
            if inspect.isclass(obj):
                yield f"{name}.{attr}", obj
                for meth, fn in sorted(vars(obj).items()):
                    if not meth.startswith("_") and inspect.isfunction(fn):
                        yield f"{name}.{attr}.{meth}", fn
            elif callable(obj) and (inspect.isfunction(obj) or hasattr(obj, "py_func")):
                yield f"{name}.{attr}", obj


def _doc(obj) -> str:
    doc = inspect.getdoc(getattr(obj, "py_func", obj)) or ""
    if inspect.ismodule(obj):
        return doc
    return doc.split("\n\n")[0]  # the summary: what the object implements


NOT_IMPLEMENTATIONS = ("etsmc.plots", "etsmc.animate", "etsmc.index", "etsmc.export", "etsmc.cli")
"""Modules that draw, list or print equations without implementing them: not indexed."""


def equation_index() -> dict[str, list[str]]:
    """``{equation number: [qualified names]}``, sorted by number."""
    index: dict[str, list[str]] = {}
    for qualname, obj in documented_objects():
        if qualname.startswith(NOT_IMPLEMENTATIONS):
            continue
        for number in equations_in(_doc(obj)):
            index.setdefault(number, []).append(qualname)
    return dict(sorted(index.items(), key=lambda kv: _key(kv[0])))


def equation_page() -> str:
    lines = ["# Equation index", "",
             "Each equation number of the article, and the code whose docstring says it "
             "implements it (for a module, its docstring; for a function or class, the first "
             "paragraph of its docstring). Generated from the docstrings when the site is "
             "built; `tests/test_docs.py` checks that every entry resolves and cites its number.",
             "", "| Equation | Implemented by |", "|---|---|"]
    for number, names in equation_index().items():
        refs = ", ".join(f"[`{n.removeprefix('etsmc.')}`][{n}]" for n in names)
        lines.append(f"| ({number}) | {refs} |")
    return "\n".join(lines) + "\n"


def _type(prop: dict, defs: dict) -> str:
    if "$ref" in prop:
        return prop["$ref"].rsplit("/", 1)[-1]
    if "const" in prop:
        return f'`"{prop["const"]}"`'
    if "enum" in prop:
        return " or ".join(f"`{json.dumps(v)}`" for v in prop["enum"])
    for union in ("anyOf", "oneOf"):
        if union in prop:
            return " or ".join(_type(p, defs) for p in prop[union])
    kind = prop.get("type", "")
    if kind == "array":
        if "prefixItems" in prop:
            return "[" + ", ".join(_type(p, defs) for p in prop["prefixItems"]) + "]"
        return f"list of {_type(prop.get('items', {}), defs)}"
    return kind or "any"


def _range(prop: dict) -> str:
    if prop.get("minItems") is not None and prop.get("minItems") == prop.get("maxItems"):
        prop = {k: v for k, v in prop.items() if k not in ("minItems", "maxItems")} | {
            "items": prop["minItems"]}
    parts = [f"{prop['items']} items"] if "items" in prop and isinstance(prop["items"], int) \
        else []
    for key, sign in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="),
                      ("exclusiveMaximum", "<"), ("minItems", "items >="),
                      ("maxItems", "items <=")):
        if key in prop:
            parts.append(f"{sign} {prop[key]:g}" if isinstance(prop[key], float)
                         else f"{sign} {prop[key]}")
    return ", ".join(parts)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(model: dict, defs: dict) -> list[str]:
    lines = ["| key | type | default | allowed |", "|---|---|---|---|"]
    required = set(model.get("required", []))
    for key, prop in model.get("properties", {}).items():
        default = "(required)" if key in required else (
            f"`{_cell(json.dumps(prop['default']))}`" if "default" in prop else "")
        if len(default) > 60:
            default = "(see the type)"
        lines.append(f"| `{key}` | {_cell(_type(prop, defs))} | {default} | "
                     f"{_cell(_range(prop))} |")
    return lines


def _naming() -> list[str]:
    """The naming rule of the keys, and every older name still accepted (from the records'
    ``renamed`` tables, so the list cannot miss one)."""
    from etsmc import components
    from etsmc.surface import SurfaceParams

    rows = []
    for role in ("surface", *components.ROLES):
        found = ({"-": SurfaceParams} if role == "surface" else components.kinds(role))
        for kind, cls in found.items():
            for older, current in getattr(cls, "renamed", {}).items():
                now = [current] if isinstance(current, str) else list(current)
                where = f"`[{role}]`" + ("" if kind == "-" else f" `kind = \"{kind}\"`")
                rows.append(f"| {where} | `{older}` | {', '.join(f'`{c}`' for c in now)} |")
    lines = ["## Names", "",
             "One name per idea, in every section: a Greek symbol is spelled out (`kappa1`, "
             "`beta2`, `omega_m`), except lambda, which is `lam` (`lambda` is a Python keyword): "
             "`surface.lam` is the article's lambda of (3.1), `controller.lam_s` its lambda_s. A "
             "numeric subscript is appended (`beta2` is beta_2 of (3.29) and of (3.42) alike), a "
             "letter subscript follows an underscore (`k_s`, `d_m`). A gain the article writes "
             "as one diagonal matrix of the observer, `kappa_1 = diag{kappa_11, kappa_12}`, is "
             "a pair `kappa1 = [2.0, 2.0]`; its entries are `observer.kappa1.0` and `.1`, and "
             "one number for the whole key sets both (in `Scenario.replace` and a tuned key; a "
             "`[montecarlo]` variation names one entry)."]
    if rows:
        lines += ["", "Older names, still read for one release with a `FutureWarning` that names "
                  "the current key (in a file, `Scenario.replace`, a `[montecarlo]` variation "
                  "and a tuned key alike); an older key that became two takes one number for "
                  "both or an array of two:", "", "| section | older name | current name |",
                  "|---|---|---|", *rows]
    return [*lines, ""]


def scenario_page() -> str:
    from etsmc.config import Scenario

    schema = Scenario.model_json_schema()
    defs = schema.get("$defs", {})
    lines = ["# Scenario reference", "",
             "Every key of a scenario file (TOML), generated from the JSON Schema of "
             "`etsmc.config.Scenario` when the site is built (`etsmc schema` prints the same "
             "schema for editors). Unknown keys are refused; a value outside its range is a "
             "one-line error naming the file, the key and the range. Sections with a `kind` "
             "take the keys of the kind chosen.", "", *_naming(), "## Top level", ""]
    lines += _table({"properties": {k: v for k, v in schema["properties"].items()
                                    if "$ref" not in v and "oneOf" not in v}}, defs)
    for section, prop in schema["properties"].items():
        refs = ([prop["$ref"]] if "$ref" in prop else
                [p["$ref"] for p in prop.get("oneOf", prop.get("anyOf", [])) if "$ref" in p])
        if not refs:
            continue
        lines += ["", f"## `[{section}]`", ""]
        for ref in refs:
            name = ref.rsplit("/", 1)[-1]
            model = defs.get(name, {})
            kind = model.get("properties", {}).get("kind", {}).get("const")
            if len(refs) > 1:
                lines += [f"### `kind = \"{kind}\"` ({name})" if kind else f"### {name}", ""]
            if model.get("description"):
                lines += [_cell(api_refs.convert(model["description"], _module_identifier)), ""]
            lines += _table(model, defs)
            nested = [_type(p, defs) for p in model.get("properties", {}).values()
                      if "$ref" in p or ("items" in p and "$ref" in p.get("items", {}))]
            for sub in dict.fromkeys(n.removeprefix("list of ") for n in nested):
                if sub in defs and sub != name:
                    lines += ["", f"`{sub}`:", "", *_table(defs[sub], defs)]
    return "\n".join(lines) + "\n"


@functools.cache
def api_modules() -> list[tuple[str, bool]]:
    """``(name, is_package)`` of every module of etsmc that has a page in the API reference
    (:func:`api_refs.has_page`), sorted by name."""
    import etsmc

    found = [("etsmc", True)] + [(m.name, m.ispkg)
                                 for m in pkgutil.walk_packages(etsmc.__path__, "etsmc.")]
    return sorted((name, pkg) for name, pkg in found if api_refs.has_page(name))


def api_path(name: str) -> str:
    """The page of module ``name``: ``api/etsmc.config.md`` (a flat folder: a package's page
    cannot meet a module's, as ``etsmc/index.md`` would meet ``etsmc.index``'s)."""
    return f"api/{name}.md"


def module_page(name: str) -> str:
    """The page of one module: mkdocstrings renders it from its docstrings."""
    return "\n".join([f"::: {name}", "    options:", "      show_root_heading: true",
                      "      show_root_full_path: true", "      heading_level: 1", ""])


def _summary(name: str) -> str:
    try:
        doc = inspect.getdoc(importlib.import_module(name)) or ""
    except Exception:  # an optional dependency missing: no summary (its page has the docstring)
        return ""
    first = doc.split("\n\n")[0].replace("\n", " ")
    return _cell(api_refs.convert(first, _module_identifier))


def _module_identifier(target: str) -> str | None:
    """A cross-reference target outside the docstrings that griffe rewrites (the summaries
    here, the schema's descriptions): the modules, which all have a page; anything else is
    shown as code."""
    return target if any(target == name for name, _ in api_modules()) else None


def api_page() -> str:
    """The API reference's first page: every module, its page and its summary."""
    lines = ["# API reference", "",
             "One page per module of etsmc, rendered from its docstrings when the site is built "
             "(numpy style; the docstrings' cross-references become links). The "
             "[equation index](equations.md) links each article equation to its code.", "",
             "| Module | Summary |", "|---|---|"]
    for name, _ in api_modules():
        lines.append(f"| [`{name}`]({api_path(name)}) | {_summary(name)} |")
    return "\n".join(lines) + "\n"


def api_nav() -> list:
    """The "API reference" section of the navigation: the overview, then each module, a
    package as a section whose first page is its own."""
    nav: list = [{"Overview": "api.md"}]
    sections = {"etsmc": nav}  # etsmc's own modules at the top; sorted: a package comes first
    for name, is_package in api_modules():
        entry = {name: api_path(name)}
        if name == "etsmc":
            nav.append(entry)
        elif is_package:
            sections[name] = [entry]
            sections[name.rsplit(".", 1)[0]].append({name: sections[name]})
        else:
            sections[name.rsplit(".", 1)[0]].append(entry)
    return nav


def api_files() -> dict[str, Callable[[], str]]:
    """Every page of the API reference: ``{path: render}``."""
    pages: dict[str, Callable[[], str]] = {"api.md": api_page}
    for name, _ in api_modules():
        pages[api_path(name)] = functools.partial(module_page, name)
    return pages


PAGES = {"scenarios.md": scenario_page, "equations.md": equation_page}
API_NAV_TITLE = "API reference"
"""The navigation entry (``mkdocs.yml``) that the API reference's pages replace."""


def on_config(config):
    """MkDocs hook: the API reference's pages in the navigation, under "API reference"."""
    for i, item in enumerate(config["nav"] or []):
        if isinstance(item, dict) and API_NAV_TITLE in item:
            config["nav"][i] = {API_NAV_TITLE: api_nav()}
    return config


def on_files(files, config):
    """MkDocs hook: add the generated pages to the site."""
    from mkdocs.structure.files import File

    for name, render in {**PAGES, **api_files()}.items():
        files.append(File.generated(config, name, content=render()))
    return files


if __name__ == "__main__":
    out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    out.mkdir(parents=True, exist_ok=True)
    for name, render in {**PAGES, **api_files()}.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(render())
        print(out / name)
