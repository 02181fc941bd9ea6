import os
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import settings

# The first call of a kernel compiles it (numba); a per-example deadline would time that, not
# the test.
settings.register_profile("etsmc", deadline=None)
settings.load_profile("etsmc")


def pytest_configure(config):
    """Before several test workers start (``pytest -n``), compile the engine once (see
    ``tests/warm.py``): with an empty numba cache each worker would compile it again."""
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", None):
        return
    from etsmc._kernel import JIT

    if not JIT:
        return
    subprocess.run([sys.executable, str(Path(__file__).with_name("warm.py")), "all"], check=False)


import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _no_figures_from_earlier_tests():
    """Each test starts with no open matplotlib figure, so that a test asserting that the code it
    tests closes its figures sees only those (a worker runs many tests in one process)."""
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")
    yield
