"""etsmc bench: a versioned benchmark of differential-drive trajectory tracking that scores any
controller on the same tasks, draws and metrics.

``load_suite("v1")`` reads the suite shipped in ``etsmc/bench/v1/suite.toml``
(:mod:`etsmc.bench.suite`); :func:`etsmc.bench.runner.run` scores entries on a tier of it;
:class:`etsmc.bench.leaderboard.Leaderboard` makes the tables and figures. ``etsmc bench`` is the
command (``docs/bench.md``).
"""

from etsmc.bench.suite import LATEST, BenchError, Entry, Suite, Task, load_suite, versions

__all__ = ["LATEST", "BenchError", "Entry", "Suite", "Task", "load_suite", "versions"]
