"""Helpers shared by the test modules."""

from __future__ import annotations

import contextlib
import subprocess
import sys
from unittest import mock

from typer.testing import CliRunner


def cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    """``etsmc ARGS`` run in this process (typer's runner), as a finished process: exit status,
    standard output and standard error. A new Python process costs about 1.4 s of imports: the
    tests run most commands here and keep a few through a real process (``tests/test_cli.py``,
    ``tests/test_bad_inputs.py``, the packaging tests)."""
    from etsmc.cli import app

    argv = ["etsmc", *(str(a) for a in args)]  # the output index records the command line
    with (contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext(),
          mock.patch.object(sys, "argv", argv)):
        result = CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=True)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return subprocess.CompletedProcess(["etsmc", *args], result.exit_code, result.stdout,
                                       result.stderr)


__all__ = ["cli"]
