"""The component registry (etsmc.components): every registered kind meets its contract, a kind
written in plain Python runs everywhere etsmc's own do, and a broken plug-in is refused in one
line while the shipped kinds keep working."""

from __future__ import annotations

import importlib.metadata
import math
import warnings
from typing import ClassVar, Literal

import numpy as np
import pytest
from pydantic.dataclasses import dataclass

import etsmc
from etsmc import components
from etsmc.components import ComponentError, check_component, kinds, register
from etsmc.components.contract import Context, layout
from etsmc.engine import PythonDriverWarning
from etsmc.metrics import run_metrics
from etsmc.params import STRICT, Positive
from etsmc.reference import REF

EVERY = [(role, kind) for role in components.ROLES if role != "reference"
         for kind in kinds(role)]


@pytest.mark.parametrize(("role", "kind"), EVERY, ids=[f"{r}-{k}" for r, k in EVERY])
def test_every_registered_kind_meets_its_contract(role, kind):
    check_component(components.get(role, kind))


def test_the_registry_is_the_schemas_list():
    """The scenario schema accepts exactly the registered kinds of each section."""
    schema = etsmc.Scenario.model_json_schema()
    text = str(schema)
    for role in ("controller", "observer", "trigger", "sensor", "actuator", "plant"):
        for kind in kinds(role):
            assert f"'{kind}'" in text, (role, kind)
    assert "kanayama" in kinds("controller")


# --------------------------------------------------------------------------- a Python kind

L = layout("Slow", "k_x", "k_y", "k_theta")


def slow_compute(p, x, t, dt, E, ref, d_hat):
    """Kanayama et al.'s Eq. (6) written in plain Python (the compiled kind's twin)."""
    vr, wr = ref[REF.v_r], ref[REF.omega_r]
    v = vr * math.cos(E[2]) + p[L.k_x] * E[0]
    w = wr + vr * (p[L.k_y] * E[1] + p[L.k_theta] * math.sin(E[2]))
    return (v - d_hat[0], w - d_hat[1]), (E[0], E[2]), x


def slow_surface(p, x, E, ref):
    return E[0], E[2]


@dataclass(frozen=True, config=STRICT)
class SlowKanayama:
    kind: Literal["slow_kanayama"] = "slow_kanayama"
    k_x: Positive = 10.0
    k_y: Positive = 64.0
    k_theta: Positive = 16.0
    name: ClassVar[str] = "slow_kanayama"
    role: ClassVar[str] = "controller"
    layout: ClassVar = L
    compiled: ClassVar[bool] = False

    def pack(self, ctx: Context) -> np.ndarray:
        return np.array([self.k_x, self.k_y, self.k_theta])

    def initial_state(self, ctx: Context) -> np.ndarray:
        return np.zeros(0)

    compute = staticmethod(slow_compute)
    surface = staticmethod(slow_surface)


@pytest.fixture(scope="module")
def slow():
    register(SlowKanayama, replace=True)
    return SlowKanayama


def short(kind: str, **more) -> etsmc.Scenario:
    return etsmc.load_scenario("exp1_case1").replace(**{
        "controller": {"kind": kind}, "simulation.duration": 3.0, "metrics.steady_start": 1.5,
        **more})


def test_a_python_kind_registered_by_a_script_runs_everywhere(slow):
    """A controller written in plain Python, registered after etsmc was imported, is a valid
    scenario section and runs in simulate (the Python driver, said once), the Monte Carlo batch
    and the robot loop, with the numbers of the compiled twin (Kanayama's, the same law)."""
    check_component(slow)
    with pytest.warns(PythonDriverWarning, match="plain Python"):
        res = etsmc.simulate(short("slow_kanayama"), checks=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        twin = etsmc.simulate(short("kanayama"), checks=False)
    assert res.status == twin.status == "ok"
    np.testing.assert_allclose(res.E, twin.E, rtol=0, atol=1e-12)
    a, b = run_metrics(res), run_metrics(twin)
    assert a["iae_x"] == pytest.approx(b["iae_x"], rel=1e-12)
    from etsmc.montecarlo import COL_METRICS, run_batch

    study = short("slow_kanayama", montecarlo={"vary": [
        {"key": "controller.k_x", "dist": "uniform", "low": 5.0, "high": 15.0}]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, rows = run_batch(study.model_dump_json(), 0, 2, 0)
        _, twins = run_batch(study.replace(**{"controller.kind": "kanayama"}).model_dump_json(),
                             0, 2, 0)
    np.testing.assert_allclose(rows[:, COL_METRICS:], twins[:, COL_METRICS:], rtol=1e-9,
                               atol=1e-12, equal_nan=True)
    tr, tt = etsmc.Tracker.from_scenario(short("slow_kanayama")), \
        etsmc.Tracker.from_scenario(short("kanayama"))
    for k in range(3):
        ca, cb = tr.step(0.01 * k, (-1.0, -1.0, 0.0)), tt.step(0.01 * k, (-1.0, -1.0, 0.0))
        assert ca.v == pytest.approx(cb.v, abs=1e-12) and ca.omega == pytest.approx(cb.omega,
                                                                                     abs=1e-12)


# --------------------------------------------------------------------------- refusals

def test_a_kind_registered_twice_is_refused_in_one_line():
    @dataclass(frozen=True, config=STRICT)
    class Impostor:
        kind: Literal["proposed"] = "proposed"
        name: ClassVar[str] = "proposed"
        role: ClassVar[str] = "controller"

    with pytest.raises(ComponentError) as exc:
        register(Impostor)
    msg = str(exc.value)
    assert "controller kind 'proposed' is registered already" in msg and "\n" not in msg
    assert components.get("controller", "proposed").__name__ == "ProposedController"


def test_a_layout_that_does_not_match_pack_fails_the_check():
    @dataclass(frozen=True, config=STRICT)
    class Short(SlowKanayama):
        kind: Literal["short_pack"] = "short_pack"
        name: ClassVar[str] = "short_pack"

        def pack(self, ctx):
            return np.array([1.0])

    with pytest.raises(ComponentError) as exc:
        check_component(Short)
    msg = str(exc.value)
    assert "short_pack" in msg and "its layout names 3" in msg and "\n" not in msg
    # registered anyway and run: refused in the same line by every driver (was an IndexError
    # inside the kernel, and "internal error" from etsmc run)
    register(Short, replace=True)
    sc = short("short_pack")
    for call in (lambda: etsmc.simulate(sc), lambda: etsmc.Tracker.from_scenario(sc)):
        with pytest.raises(ComponentError, match=r"controller kind 'short_pack': pack\(ctx\) "
                           r"has 1 values, its layout names 3"):
            call()


def test_check_component_catches_a_kernel_that_breaks_its_contract():
    def mutating(p, x, t, dt, E, ref, d_hat):
        p[0] = 99.0  # writes into its parameters
        return (0.0, 0.0), (0.0, 0.0), x

    @dataclass(frozen=True, config=STRICT)
    class Rude(SlowKanayama):
        kind: Literal["rude"] = "rude"
        name: ClassVar[str] = "rude"
        compute = staticmethod(mutating)

    with pytest.raises(ComponentError, match="changed its input argument 0"):
        check_component(Rude)


def test_a_plugin_that_does_not_import_is_refused_when_used(monkeypatch):
    """An entry point that fails to import is kept in broken(); the shipped kinds still work, and
    a scenario naming a kind nobody registered says which plug-in failed."""
    ep = importlib.metadata.EntryPoint(name="bad", value="no_such_module_xyz:Thing",
                                       group=components.ENTRY_POINT_GROUP)
    monkeypatch.setattr(components.metadata, "entry_points",
                        lambda group: [ep] if group == components.ENTRY_POINT_GROUP else [])
    monkeypatch.setitem(components._STATE, "plugins", False)
    monkeypatch.setattr(components, "_BROKEN", {})
    found = components.broken()
    assert "bad" in found and "does not import" in found["bad"] and "\n" not in found["bad"]
    assert "proposed" in kinds("controller")  # the shipped kinds keep working
    with pytest.raises(ComponentError) as exc:
        components.get("controller", "thing")
    assert "no_such_module_xyz" in str(exc.value) and "\n" not in str(exc.value)


# --------------------------------------------------------------------------- its own theory

def _k_y_condition(self, bounds):
    """A condition of the kind's own: k_y >= k_x^2 / 4 (a made-up rule, for the test)."""
    from etsmc.checks import Row

    need = self.k_x ** 2 / 4.0
    return [Row("slow_kanayama.k_y", "k_y large enough", "(test)", f"k_y >= {need:g}",
                f"k_y = {self.k_y:g}", self.k_y >= need, values={"v_m": bounds.v_m})]


def test_a_kinds_own_conditions_join_the_report_and_the_guard(slow, monkeypatch):
    from etsmc.checks import CheckWarning, check

    monkeypatch.setattr(SlowKanayama, "conditions", _k_y_condition, raising=False)
    holds = check(short("slow_kanayama"))
    row = next(r for r in holds.rows if r.key == "slow_kanayama.k_y")
    assert row.holds is True and row.values["v_m"] == pytest.approx(0.7)
    assert not any(r.key == "controller.slow_kanayama" for r in holds.rows)  # not "no conditions"
    fails = short("slow_kanayama", **{"controller.k_x": 20.0})
    assert "slow_kanayama.k_y" in [r.key for r in check(fails).violated]
    with pytest.warns(CheckWarning, match="slow_kanayama.k_y"):
        etsmc.simulate(fails.replace(**{"simulation.duration": 0.1}))
    # a kind whose conditions are not rows is refused in one line naming it
    monkeypatch.setattr(SlowKanayama, "conditions", lambda self, bounds: ["k_y is fine"])
    with pytest.raises(etsmc.ScenarioError, match=r"controller kind 'slow_kanayama': "
                       r"conditions\(bounds\) must return etsmc.checks.Row"):
        check(short("slow_kanayama"))


def test_a_one_file_controller_runs_from_the_command_line_through_etsmc_plugins(tmp_path):
    """docs/extending.md's controller, saved as a file and named in ETSMC_PLUGINS, is a kind of
    every command (a fresh process reads the variable); a module that does not import is named
    in the one-line error of a scenario that needs its kind. Before: the command line knew only
    installed packages' kinds."""
    import os
    import re
    import subprocess
    import sys
    from pathlib import Path

    doc = (Path(__file__).parent.parent / "docs" / "extending.md").read_text()
    (tmp_path / "my_pd.py").write_text(
        re.search(r"## A controller in one file\n\n```python\n(.*?)```", doc, re.S).group(1))
    (tmp_path / "mine.toml").write_text(
        'name = "mine"\n[simulation]\nduration = 2.0\n[metrics]\nsteady_start = 1.0\n'
        '[robot]\ninitial_pose = [-0.5, -0.5, 0.0]\n[controller]\nkind = "my_pd"\n')

    def etsmc(plugins, *args):
        env = {**os.environ, "ETSMC_PLUGINS": plugins}
        return subprocess.run([sys.executable, "-m", "etsmc.cli", *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=600)

    r = etsmc("my_pd.py", "run", "mine.toml", "--out", "r", "--no-figures", "-q")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r" / "metrics.json").exists()
    r = etsmc("missing_module.py", "check", "mine.toml")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "got 'my_pd'" in r.stderr and "ETSMC_PLUGINS module 'missing_module.py' does not " \
        "import: FileNotFoundError" in r.stderr


def test_a_plain_python_kind_leaves_the_compiled_loop_and_its_cache_as_they_are():
    """A kind in plain Python (run by the Python driver) adds nothing to the compiled loop: the
    generated module, and so numba's cached compilation, stay the same (a plug-in's Python
    controller used to force a cold compile of an identical loop); a compiled kernel does not."""
    from etsmc.components import generate
    from etsmc.dispatch import SIGNATURES, tables

    base = tables()
    name = next(n for n, (role, *_rest) in SIGNATURES.items() if role == "controller")
    plain = {**base, name: (*base[name], slow_compute)}
    assert generate.source(plain) == generate.source(base)
    assert generate._fingerprint(generate.source(plain), plain) == \
        generate._fingerprint(generate.source(base), base)
    compiled = {**base, name: (*base[name], base[name][0])}  # a compiled kernel: a new branch
    assert generate.source(compiled) != generate.source(base)
