import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import settings

# The first call of a kernel compiles it (numba); a per-example deadline would time that, not
# the test.
settings.register_profile("etsmc", deadline=None)
settings.load_profile("etsmc")
