"""What a command of the command line says besides its result (:class:`Output`), the
``--quiet`` / ``-q`` and ``--verbose`` options every command has (:func:`with_verbosity`), and
the one line before the engine is compiled (:func:`compile_notice`)."""

from __future__ import annotations

import contextlib
import functools
import inspect
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Annotated

import typer

QUIET, NORMAL, VERBOSE = 0, 1, 2
"""Verbosity levels of :class:`Output`."""
MAX_KEYS = 8
"""Keys of violated conditions named in the summary line (the rest counted)."""


class Output:
    """What one command says on standard error besides its errors, at its end.

    Each distinct warning once (also Python's, without its source line); the theory checks'
    :class:`etsmc.checks.CheckWarning` of every run counted into one summary line naming the
    violated keys and where every row is (``recorded``: the files the command wrote them to,
    and ``etsmc check``). ``VERBOSE`` says each violated row too; ``QUIET`` nothing.
    """

    def __init__(self) -> None:
        self.level = NORMAL
        self.lines: dict[str, None] = {}
        self.reports: list = []
        """The report of every run whose conditions were violated, in order."""
        self.recorded: list[Path] = []
        self.source: str | None = None
        """The SCENARIO argument, when the command has one."""

    def warn(self, line: str) -> None:
        self.lines.setdefault(line)

    def python_warning(self, message, category, filename, lineno, file=None, line=None) -> None:
        """:func:`warnings.showwarning` while a command runs."""
        report = getattr(message, "report", None)
        if report is not None:
            self.reports.append(report)
            return
        where = f" ({category.__name__}, {filename}:{lineno})" if self.level >= VERBOSE else ""
        self.warn(" ".join(str(message).split()) + where)  # one line, whatever the message

    def drop(self) -> None:
        self.lines.clear()
        self.reports.clear()

    def summary(self) -> str | None:
        """The one line of the violated conditions (None when none is)."""
        if not self.reports:
            return None
        keys = list(dict.fromkeys(r.key for rep in self.reports for r in rep.violated))
        names = list(dict.fromkeys(rep.scenario for rep in self.reports))
        shown = ", ".join(keys[:MAX_KEYS]) + (f" and {len(keys) - MAX_KEYS} more"
                                              if len(keys) > MAX_KEYS else "")
        runs = len(self.reports)
        if runs == 1:
            head = f"{names[0]}: {len(keys)} of the article's conditions violated ({shown})"
        else:
            head = (f"{len(keys)} of the article's conditions violated in {runs} runs of "
                    f"{len(names)} scenario{'s' * (len(names) != 1)} ({shown})")
        check = (f"'etsmc check {self.source}'" if self.source is not None and len(names) == 1
                 else "'etsmc check SCENARIO'")
        where = ", ".join([*map(str, dict.fromkeys(self.recorded)), check])
        more = "" if self.level >= VERBOSE else ", or --verbose"
        return (f"{head}; the run{'s' * (runs != 1)} went on without their guarantees; every "
                f"row: {where}{more}")

    def flush(self) -> None:
        lines = list(self.lines)
        if self.level >= VERBOSE:
            lines += list(dict.fromkeys(f"{rep.scenario}: {r.warning()}" for rep in self.reports
                                        for r in rep.violated))
        summary = self.summary()
        lines += [summary] if summary else []
        if self.level > QUIET:
            for line in lines:
                typer.echo(f"warning: {line}", err=True)
        self.drop()


Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Say nothing but errors and the "
                                     "results: no warnings, no progress.")]
Verbose = Annotated[bool, typer.Option("--verbose", help="Say every warning in full: each "
                                       "violated condition of the theory checks.")]


def with_verbosity(command: Callable, set_level: Callable[[bool, bool], None]) -> Callable:
    """``command`` (a typer command's function) with the options ``--quiet`` / ``-q`` and
    ``--verbose``, given to ``set_level(quiet, verbose)`` before it runs."""
    signature = inspect.signature(command, eval_str=True)
    extra = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=False,
                               annotation=kind) for name, kind in (("quiet", Quiet),
                                                                   ("verbose", Verbose))]

    @functools.wraps(command)
    def wrapper(*args, quiet: bool = False, verbose: bool = False, **kwargs):
        set_level(quiet, verbose)
        return command(*args, **kwargs)

    wrapper.__signature__ = signature.replace(parameters=[*signature.parameters.values(), *extra])
    wrapper.__annotations__ = {**{n: p.annotation for n, p in signature.parameters.items()},
                               "quiet": Quiet, "verbose": Verbose}
    return wrapper


COMPILE_NOTICE = ("compiling the engine's loop for this kind of run (about a minute on a 2-core "
                  "machine; cached afterwards)")
"""What a command says on standard error before numba compiles the engine's loop."""
LOOP_MODULES = "etsmc_loop_"
"""How the generated loop's modules are named (:func:`etsmc.components.generate.compiled`)."""


@contextlib.contextmanager
def compile_notice(say: Callable[[], None]) -> Iterator[None]:
    """Within the block, call ``say()`` once, just before numba starts compiling a function of
    the engine's generated loop (:data:`LOOP_MODULES`).

    numba's ``"numba:compile"`` event (:mod:`numba.core.event`) fires only when a function is
    not found in its on-disk cache, so a warm run says nothing and costs nothing; the small
    kernels compiled on their own (a few seconds) are not announced. Without numba (or with
    ``ETSMC_JIT=0``) nothing is compiled and the block runs as it is. Compiles in worker
    processes are not seen here.
    """
    from etsmc._kernel import JIT

    if not JIT:
        yield
        return
    from numba.core import event

    class _Notice(event.Listener):
        said = False

        def on_start(self, ev: event.Event) -> None:
            fn = getattr(ev.data.get("dispatcher"), "py_func", None)
            if not self.said and getattr(fn, "__module__", "").startswith(LOOP_MODULES):
                self.said = True
                say()

        def on_end(self, ev: event.Event) -> None:
            pass

    with event.install_listener("numba:compile", _Notice()):
        yield
