"""Cross-references of the API reference, made when the site is built.

The docstrings of etsmc are written for ``help()`` and for Sphinx: they cite other objects with
Sphinx roles (``:func:`simulate```, ``:class:`~etsmc.result.Result```) and the article notes as
"article notes, item N". mkdocstrings renders neither as a link, so :class:`RolesExtension`, a
griffe extension that mkdocstrings-python loads (``extensions:`` in ``mkdocs.yml``), rewrites each
docstring once the package is loaded:

- a role becomes an autorefs cross-reference ``[`shown`][identifier]`` when its target resolves,
  in the scope of the docstring's object as Python would see it (its module's imports, its
  class's members), to an object that the API reference renders (so that the reference has an
  anchor); otherwise it becomes code, ``` `shown` ```: a name outside etsmc (``ValueError``,
  ``pandas.DataFrame``), a private object or one without a docstring;
- "article notes, item N" becomes a link to that item of ``article-notes.md`` (``#item-N``).

The source files are not changed: the same docstrings still read well in ``help()``.
:func:`convert` is the text transformation on its own, which ``gen_pages.py`` also applies to
the descriptions that the scenario reference takes from the schema.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?P<kind>func|class|mod|data|meth|attr|obj|exc|const):"
                  r"`(?P<text>[^`]+)`")
"""A Sphinx role of the Python domain: ``:func:`target```, ``:class:`~pkg.mod.Name```,
``:meth:`title <target>```, ``:func:`!not_linked```."""
ARTICLE_NOTE = re.compile(r"\barticle notes, item (?P<n>\d+)\b")
"""A citation of an item of ``docs/article-notes.md``."""
PRIVATE = re.compile(r"^_[^_]")
"""mkdocstrings-python's default filter: members whose name matches are not rendered."""


def has_page(module: str) -> bool:
    """Whether the API reference gives the module ``module`` (a dotted name) a page of its
    own: every module none of whose names is private (``etsmc._kernel`` has none)."""
    return not any(PRIVATE.match(part) for part in module.split("."))


def convert(text: str, resolve: Callable[[str], str | None]) -> str:
    """``text`` with each Sphinx role replaced by an autorefs cross-reference
    ``[`shown`][identifier]`` (``identifier = resolve(target)``) or, when ``resolve`` gives
    ``None``, by code; and each "article notes, item N" by a link to that item.

    ``shown`` follows Sphinx: the target as written, its last component with ``~``, the title
    of ``title <target>``; ``!target`` is never linked.
    """

    def role(m: re.Match) -> str:
        body = m["text"].strip()
        if body.endswith(">") and " <" in body:  # :func:`title <target>`
            shown, target = body[:-1].split(" <", 1)
            shown, target = shown.strip(), target.strip()
        else:
            target = body.lstrip("!~")
            shown = target.rsplit(".", 1)[-1] if body.startswith("~") else target
        if body.startswith("!"):
            return f"`{shown}`"
        identifier = resolve(target.lstrip(".").removesuffix("()"))
        return f"[`{shown}`][{identifier}]" if identifier else f"`{shown}`"

    text = ROLE.sub(role, text)
    return ARTICLE_NOTE.sub(lambda m: f"[{m[0]}][item-{m['n']}]", text)


def _members(obj: griffe.Object) -> Iterator[griffe.Object | griffe.Alias]:
    return iter(obj.members.values())


def objects(pkg: griffe.Module) -> Iterator[griffe.Object]:
    """Every object defined in ``pkg`` (modules, classes, functions, attributes), not the
    names it imports."""
    yield pkg
    for member in _members(pkg):
        if not member.is_alias:
            yield from objects(member)


def _shown(member: griffe.Object | griffe.Alias) -> bool:
    """Whether mkdocstrings-python, with this site's options (its default filters,
    ``show_if_no_docstring: false``, no submodules), renders ``member`` on its parent's page:
    a public name, with a docstring of its own or among its members, and, if imported, exported
    (the templates' ``not member.is_imported or member.is_public``)."""
    if PRIVATE.match(member.name):
        return False
    try:
        return (not member.is_module and bool(member.has_docstrings)
                and (not member.is_alias or member.is_public))
    except (griffe.AliasResolutionError, griffe.CyclicAliasError):
        return False  # an alias of something outside the loaded packages


def anchors(pkg: griffe.Module) -> set[str]:
    """The identifiers that the API reference's pages will hold for ``pkg``: each module with
    a page of its own, and every member rendered on it, at any depth."""
    out: set[str] = set()

    def visit(obj: griffe.Object | griffe.Alias) -> None:
        out.add(obj.path)
        if obj.is_alias:  # rendered under its own path; links go to the original instead
            return
        for member in _members(obj):
            if _shown(member):
                visit(member)

    for module in objects(pkg):
        if module.is_module and has_page(module.path):
            visit(module)
    return out


def resolver(obj: griffe.Object, collection: Any, rendered: set[str]
             ) -> Callable[[str], str | None]:
    """The ``resolve`` of :func:`convert` for the docstring of ``obj``: a target named as
    Python would name it from ``obj`` (``Scenario``, ``Scenario.replace``, ``etsmc.config``),
    to the identifier of the object it names if that object is rendered (the original of an
    imported name, else the name under which it is exported), else ``None``."""

    def resolve(target: str) -> str | None:
        head, _, rest = target.partition(".")
        try:
            path = obj.resolve(head)
        except griffe.NameResolutionError:
            if head not in collection.members:
                return None
            path = head
        full = f"{path}.{rest}" if rest else path
        try:
            found = collection[full]
            original = found.final_target.path if found.is_alias else found.path
        except (KeyError, ValueError, griffe.AliasResolutionError, griffe.CyclicAliasError):
            return None
        return next((p for p in (original, full) if p in rendered), None)

    return resolve


class RolesExtension(griffe.Extension):
    """Rewrites the docstrings of each loaded package with :func:`convert` (module docstring)."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any
                   ) -> None:
        rendered = anchors(pkg)
        for obj in objects(pkg):
            if obj.docstring is not None:
                resolve = resolver(obj, loader.modules_collection, rendered)
                obj.docstring.value = convert(obj.docstring.value, resolve)
