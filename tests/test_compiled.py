"""The compiled engine against the reference engine on every shipped scenario."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from etsmc import load_scenario, shipped_scenarios, simulate
from etsmc._kernel import JIT

pytestmark = pytest.mark.skipif(not JIT, reason="numba not available")


def rel_close(a, b, rtol=1e-9):
    scale = np.maximum(np.abs(a), np.abs(b))
    return np.all(np.abs(a - b) <= rtol * np.maximum(scale, 1e-300) + 1e-12)


@pytest.mark.parametrize("name", shipped_scenarios())
def test_compiled_equals_reference(name):
    sc = load_scenario(name)
    sc = sc.replace(**{"simulation.duration": min(sc.simulation.duration, 10.0)})
    ref = simulate(sc, engine="reference")
    fast = simulate(sc, engine="compiled")
    assert ref.status == fast.status and len(ref.t) == len(fast.t)
    for key in ("q", "E", "V", "s", "d", "d_hat"):
        assert rel_close(getattr(ref, key), getattr(fast, key)), key
    assert np.array_equal(ref.event, fast.event)


def test_compiled_equals_pure_python():
    """With ETSMC_JIT=0 every kernel runs as plain Python: the same numbers to 1e-9."""
    code = ("import json, etsmc; sc = etsmc.load_scenario('exp1_case1').replace("
            "**{'simulation.duration': 3.0}); r = etsmc.simulate(sc); "
            "print(json.dumps({'E': r.E.tolist(), 'V': r.V.tolist()}))")
    env = dict(os.environ, ETSMC_JIT="0")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    pure = json.loads(out.stdout)
    fast = simulate(load_scenario("exp1_case1").replace(**{"simulation.duration": 3.0}))
    assert rel_close(np.array(pure["E"]), fast.E) and rel_close(np.array(pure["V"]), fast.V)
