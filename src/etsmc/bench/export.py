"""The tasks of a tier as scenario files: ``DIR/ENTRY/TASK.toml`` for each entry.

Each file is the scenario the benchmark runs (:meth:`etsmc.bench.suite.Task.scenario`): ``etsmc
montecarlo FILE --runs POSES --seed SEED`` repeats the benchmark's runs of that entry on that task
(the same rows), and ``etsmc run FILE`` its first run (the file's own initial pose and seed are
the first pose's). A recorded path is copied into ``DIR/paths/``.
"""

from __future__ import annotations

import shutil
from pathlib import Path, PurePosixPath

from etsmc.bench.suite import SCENARIO_FILES, Entry, Suite
from etsmc.result import write_text_atomic
from etsmc.tuning.results import toml_text


def export_tasks(suite: Suite, tier: str, entries: dict[str, Entry], out: Path) -> list[Path]:
    """Write the scenario file of every (entry, task) of ``tier`` into ``out``; return them."""
    out = Path(out)
    poses, seed = suite.tiers[tier].poses, suite.suite.seed
    written = []
    for task in suite.tasks(tier):
        for name, entry in entries.items():
            data, _ = task.scenario(name, entry)
            ref = data["reference"]
            if "file" in ref and not Path(ref["file"]).is_absolute():
                source = SCENARIO_FILES.joinpath(*PurePosixPath(ref["file"]).parts)
                target = out / "paths" / PurePosixPath(ref["file"]).name
                if not target.exists():
                    target.parent.mkdir(parents=True, exist_ok=True)
                    with source.open("rb") as src, open(target, "wb") as dst:
                        shutil.copyfileobj(src, dst)
                data["reference"] = {**ref, "file": f"../paths/{target.name}"}
            header = (f"{suite.tag}, tier {tier}, task {task.name}, entry {name} "
                      f"({entry.label})\n"
                      f"etsmc montecarlo THIS --runs {poses} --seed {seed}: the benchmark's runs;\n"
                      "etsmc run THIS: its first run (this file's initial pose and seed).")
            path = out / name / f"{task.name}.toml"
            write_text_atomic(path, toml_text(data, header))
            written.append(path)
    return written


__all__ = ["export_tasks"]
