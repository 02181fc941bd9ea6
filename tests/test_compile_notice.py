"""The one line before a cold compile of the engine (issue 19): said once when numba compiles
the generated loop, never on a warm run, never under --quiet."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import types

import pytest
from helpers import cli as etsmc

from etsmc._kernel import JIT
from etsmc.verbosity import COMPILE_NOTICE, LOOP_MODULES, compile_notice

pytestmark = pytest.mark.skipif(not JIT, reason="nothing is compiled without numba")


def _loop_module(name: str, cache: bool = False, folder=None) -> types.ModuleType:
    """A module named like a generated loop, with one numba function ``f`` (``cache``: on disk,
    beside the module's file in ``folder``)."""
    text = textwrap.dedent(f"""
        import numba

        @numba.njit(cache={cache})
        def f(x):
            return 2 * x + 1
        """)
    if folder is None:
        module = types.ModuleType(name)
        exec(compile(text, f"<{name}>", "exec"), module.__dict__)
        return module
    path = folder / f"{name}.py"
    path.write_text(text)
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_said_once_when_the_loop_compiles_and_not_when_it_is_compiled():
    loop = _loop_module(f"{LOOP_MODULES}test_once")
    other = _loop_module("not_the_loop")
    said = []
    with compile_notice(lambda: said.append(1)):
        other.f(1)  # another function's compile: not the engine's
        assert said == []
        loop.f(1)
        loop.f(1.5)  # a second signature: compiled again, said once all the same
    assert said == [1]
    said.clear()
    with compile_notice(lambda: said.append(1)):
        loop.f(2)  # compiled already
    assert said == []


def test_a_loop_loaded_from_numbas_disk_cache_says_nothing(tmp_path):
    """A new process that finds the compiled loop on disk (a warm run) is silent; the first one,
    with an empty cache, is not."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(os.path.dirname(__file__))!r})
        from pathlib import Path
        from test_compile_notice import _loop_module
        from etsmc.verbosity import compile_notice
        loop = _loop_module("{LOOP_MODULES}disk", cache=True, folder=Path({str(tmp_path)!r}))
        with compile_notice(lambda: print("NOTICE")):
            print(loop.f(3))
        """)
    runs = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           check=True).stdout.split() for _ in range(2)]
    assert runs == [["NOTICE", "7"], ["7"]]
    assert list((tmp_path / "__pycache__").glob(f"{LOOP_MODULES}disk.f-*.nbi"))


@pytest.mark.parametrize(("flag", "lines"), [((), 1), (("--quiet",), 0), (("-q",), 0)])
def test_the_command_says_it_on_stderr_unless_quiet(monkeypatch, flag, lines):
    """A command during which the engine's loop compiles says :data:`COMPILE_NOTICE` once on
    standard error (before its result), none under --quiet; stdout is the result alone."""
    import etsmc.cli as cli

    loop = _loop_module(f"{LOOP_MODULES}cli_{len(flag)}_{flag[:1]}")
    real = cli.load_scenario

    def load_and_compile(name):
        loop.f(1)  # what the engine's first run does on a cold cache
        return real(name)

    monkeypatch.setattr(cli, "load_scenario", load_and_compile)
    p = etsmc("check", "exp1_case1", *flag)
    assert p.returncode == 0
    assert p.stderr.splitlines().count(COMPILE_NOTICE) == lines
    assert COMPILE_NOTICE not in p.stdout
    p = etsmc("check", "exp1_case1", *flag)  # compiled now: a warm run is silent
    assert COMPILE_NOTICE not in p.stderr


@pytest.mark.slow
def test_a_fresh_cache_says_it_once_a_warm_one_never(tmp_path):
    """``etsmc run`` in new processes on an empty ``$ETSMC_CACHE_DIR``: said once (not under
    --quiet), and not again once the loop is cached (each cold run compiles the engine: about a
    minute each on the shared 2-core machine)."""
    def run(cache, *flag):
        env = {**os.environ, "ETSMC_CACHE_DIR": str(tmp_path / cache)}
        p = subprocess.run([sys.executable, "-m", "etsmc.cli", "run", "exp1_case1", "--out",
                            str(tmp_path / f"out-{cache}"), "--no-figures", *flag],
                           capture_output=True, text=True, env=env)
        assert p.returncode == 0, p.stderr
        return p.stderr.splitlines().count(COMPILE_NOTICE)

    assert run("a", "--quiet") == 0  # cold, quiet
    assert run("a") == 0  # warm
    assert run("b") == 1  # cold
