"""The compiled loop of a registry of components: generated, compiled once, cached on disk.

The loop of :mod:`etsmc.engine` and the Monte Carlo batch are written once, as templates
(:func:`etsmc._kernel.template`) that reach the components' kernels through the dispatch
functions of :mod:`etsmc.dispatch`. For the compiled driver this module writes a Python module
holding

- one ``@kernel`` dispatch function per kernel role (:data:`etsmc.dispatch.SIGNATURES`), an
  ``if`` chain over the compiled kernels of the registered kinds (their codes those of
  :func:`etsmc.dispatch.codes`), so that numba inlines every component kernel into the loop;
- the templates' source, each under ``@kernel`` with its options, and the names they use;

into a cache directory (:func:`cache_dir`), under a name that is the hash of its text and of
every source file it depends on (etsmc's own and the plug-ins' kernel modules): numba caches its
compiled code beside it, so a registry is compiled once (about 30 s) and loaded afterwards, a
new plug-in (or an edited kernel) gets its own module, and no stale compiled loop is ever
loaded. The shipped kinds alone give the same module on every run of a given etsmc.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import inspect
import os
import re
import sys
import tempfile
import textwrap
import types
from pathlib import Path

TEMPLATES = ("etsmc.engine:sensor_step", "etsmc.engine:controller_step",
             "etsmc.engine:actuator_step", "etsmc.engine:control_step", "etsmc.engine:run_loop",
             "etsmc.montecarlo:batch_metrics")
"""The loop's templates, in an order where each is defined before its callers."""


def cache_dir() -> Path:
    """Where generated loops go: ``$ETSMC_CACHE_DIR``, else ``$XDG_CACHE_HOME/etsmc`` (by default
    ``~/.cache/etsmc``), else a folder of the system's temporary directory."""
    for candidate in (os.environ.get("ETSMC_CACHE_DIR"),
                      os.path.join(os.environ.get("XDG_CACHE_HOME") or
                                   os.path.join(os.path.expanduser("~"), ".cache"), "etsmc")):
        if candidate:
            try:
                path = Path(candidate)
                path.mkdir(parents=True, exist_ok=True)
                if os.access(path, os.W_OK):
                    return path
            except OSError:
                continue
    path = Path(tempfile.gettempdir()) / f"etsmc-{os.getuid() if hasattr(os, 'getuid') else 0}"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _templates() -> list[types.FunctionType]:
    out = []
    for ref in TEMPLATES:
        module, name = ref.split(":")
        out.append(getattr(importlib.import_module(module), name))
    return out


def _names(code: types.CodeType) -> set[str]:
    """The global names a function's code (and its nested code) may read."""
    found = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            found |= _names(const)
    return found


def _import_line(name: str, obj, home: str) -> str:
    """How the generated module gets the global ``name`` (``obj``) of a template of module
    ``home``."""
    if isinstance(obj, types.ModuleType):
        return f"import {obj.__name__} as {name}"
    target = getattr(obj, "py_func", obj)  # a numba dispatcher: its Python function's place
    module, qual = getattr(target, "__module__", None), getattr(target, "__qualname__", None)
    if module and qual and "." not in qual and (callable(obj) or isinstance(obj, type)):
        return f"from {module} import {qual} as {name}" if qual != name else \
            f"from {module} import {name}"
    return f"from {home} import {name}"  # a constant of the template's own module


def _dispatch_source(tables: dict[str, tuple]) -> tuple[list[str], list[str]]:
    """``(import lines, source)`` of the compiled dispatch functions."""
    from etsmc.dispatch import SIGNATURES

    imports, parts = [], []
    for name, (_, _, args, returns) in SIGNATURES.items():
        entries = [(i, k) for i, k in enumerate(tables[name]) if hasattr(k, "py_func")]
        call = "return " if returns else ""
        lines = [f"@kernel\ndef {name}(code, {args}):",
                 f'    """Generated dispatch of ``{name}`` (:mod:`etsmc.dispatch`)."""']
        if not entries:
            lines.append("    raise ValueError('no compiled kernel')" if returns else "    return")
        for j, (i, k) in enumerate(entries):
            alias = f"_{name}_{i}"
            imports.append(f"from {k.py_func.__module__} import {k.py_func.__qualname__} as "
                           f"{alias}")
            body = f"{call}{alias}({args})" + ("" if returns else "\n        return")
            if j < len(entries) - 1:
                lines.append(f"    if code == {i}:\n        {body}")
            else:
                lines.append(f"    {call}{alias}({args})")
        parts.append("\n".join(lines))
    return imports, parts


_DECORATOR = re.compile(r"^@template(\(.*?\))?\s*$", re.M)


def source(tables: dict[str, tuple] | None = None) -> str:
    """The text of the generated module for ``tables`` (by default the current registry's,
    :func:`etsmc.dispatch.tables`)."""
    from etsmc.dispatch import SIGNATURES
    from etsmc.dispatch import tables as current

    tables = tables if tables is not None else current()
    templates = _templates()
    local = set(SIGNATURES) | {fn.__name__ for fn in templates}
    imports: dict[str, str] = {}
    bodies = []
    for fn in templates:
        for name in sorted(_names(fn.__code__)):
            if name in local or name not in fn.__globals__ or name in imports:
                continue
            imports[name] = _import_line(name, fn.__globals__[name], fn.__module__)
        opts = fn.__etsmc_template__
        text = textwrap.dedent(inspect.getsource(fn))
        args = ", ".join(f"{k}={v!r}" for k, v in opts.items() if v is not True)
        text = _DECORATOR.sub(f"@kernel({args})" if args else "@kernel", text, count=1)
        bodies.append(text)
    kernel_imports, dispatch = _dispatch_source(tables)
    head = ['"""The compiled loop of one registry of etsmc components (generated by',
            'etsmc.components.generate; do not edit: every change to etsmc or to a plug-in',
            'makes another file)."""', "", "from etsmc._kernel import kernel",
            *sorted(set(imports.values())), *kernel_imports]
    return "\n".join(head) + "\n\n\n" + "\n\n\n".join(dispatch + bodies) + "\n"


def _sources(functions) -> list[Path]:
    """The source files of ``functions`` and of every function (compiled or not) they call,
    found through the names their code reads: what the compiled loop is made of."""
    seen: set[int] = set()
    files: dict[Path, None] = {}
    todo = [getattr(f, "py_func", f) for f in functions]
    while todo:
        fn = todo.pop()
        if id(fn) in seen or not isinstance(fn, types.FunctionType):
            continue
        seen.add(id(fn))
        try:
            files[Path(inspect.getsourcefile(fn))] = None
        except TypeError:
            continue
        for name in _names(fn.__code__):
            obj = fn.__globals__.get(name)
            target = getattr(obj, "py_func", obj)
            if isinstance(target, types.FunctionType):
                todo.append(target)
    return list(files)


def _fingerprint(text: str, tables: dict[str, tuple]) -> str:
    """A hash of the generated text and of every source file its compiled code comes from (the
    templates, the compiled kernels and the functions they call): an edit of any of them gives
    another module, and numba's cache never serves a stale loop; a plain-Python kind changes
    neither."""
    h = hashlib.sha256(text.encode())
    # only the compiled kernels are the loop's code: a kind in plain Python (a plug-in's, run by
    # the Python driver) leaves the loop as it is, and so its cached compilation
    kernels = (k for t in tables.values() for k in t if hasattr(k, "py_func"))
    for f in sorted(_sources([*_templates(), *kernels])):
        try:
            h.update(f.read_bytes())
        except OSError:
            continue
    return h.hexdigest()[:20]


@functools.cache
def compiled() -> types.ModuleType:
    """The compiled loop of the current registry (generated and imported once per process;
    compiled by numba on first use, then loaded from its cache)."""
    from etsmc.dispatch import tables as current

    tables = current()
    text = source(tables)
    name = f"etsmc_loop_{_fingerprint(text, tables)}"
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)  # atomic: a process that loses the race writes the same text
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def reset() -> None:
    """Forget the compiled loop (after a kind is registered while running, as a test does)."""
    compiled.cache_clear()


__all__ = ["TEMPLATES", "cache_dir", "compiled", "reset", "source"]
