"""Fill numba's on-disk cache before the test workers start (``tests/conftest.py``).

With an empty cache, every test process compiles the engine's loops itself, and two workers that
compile the same kernel at once write the same cache files (one overwrites the other's index, so
a later process compiles again). Compiling once here, in two processes that share the work, lets
every worker load the kernels instead. ``python tests/warm.py PART`` compiles one part: ``engine``
(the single-run loop and the metrics), ``online`` (the online step, compiled on its own) or
``batch`` (the Monte Carlo batch, best after ``engine`` has put the loop in the cache: a loop
loaded from the cache links into the batch in a third of the time of one compiled in the same
process, but it cannot wait: the batch's own compilation takes longer than the loop's).
:func:`warm` runs ``batch`` beside ``engine`` then ``online``: about 45 s on two cores with an
empty cache, 3 s with a full one.
"""

from __future__ import annotations

import sys
import warnings


def engine() -> None:
    import etsmc

    sc = etsmc.load_scenario("exp2_proposed_et").replace(**{"simulation.duration": 0.05})
    etsmc.tracking_metrics(etsmc.simulate(sc), sc.metrics)


def online() -> None:
    import etsmc

    sc = etsmc.load_scenario("exp2_proposed_et").replace(**{"simulation.duration": 0.05})
    etsmc.Tracker.from_scenario(sc).step(0.0, (0.0, 0.0, 0.0))


def batch() -> None:
    import etsmc
    from etsmc.montecarlo import run_batch

    sc = etsmc.load_scenario("mc_exp1_robustness").replace(**{"simulation.duration": 0.05,
                                                              "metrics.steady_start": 0.0})
    run_batch(sc.model_dump_json(), 0, 1, 0)


def warm() -> None:
    """Every part, in child processes: ``batch`` beside ``engine`` then ``online``."""
    import subprocess

    run = lambda part: subprocess.Popen([sys.executable, __file__, part])
    beside = run("batch")
    run("engine").wait()
    run("online").wait()
    beside.wait()


if __name__ == "__main__":
    warnings.simplefilter("ignore")
    {"engine": engine, "online": online, "batch": batch, "all": warm}[sys.argv[1]]()
