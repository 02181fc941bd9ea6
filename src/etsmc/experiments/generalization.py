"""The generalisation study: do the article's conclusions survive outside its world?

Each of the article's schemes (the proposed controller, its event-triggered form, FSMC + Do1,
FC + Do2 and the reconstruction of Nath et al.'s ETSMC) on each reference (the article's circle,
a figure-eight, a waypoint course, a straight line) and each plant (the article's kinematic
robot; the same with wheel-speed limits; with pose-sensor noise; a dynamic robot with motors and
wheel limits; the MuJoCo robot when the extra is installed, without and with the actuator stage
told its wheel-speed limit, 20 rad/s). Every run starts 0.3 m behind and to
the right of the reference's start, at rest, under the disturbance (4.7), for 60 s.

``etsmc study generalization --out DIR`` writes ``DIR/studies/generalization.md`` (the verdicts
and the table), ``generalization.csv`` and ``generalization.png``.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from etsmc.config import Scenario, load_scenario
from etsmc.experiments.tables import csv_text, markdown_rows
from etsmc.metrics import run_metrics
from etsmc.result import write_text_atomic
from etsmc.simulate import simulate

SCHEMES = {
    "proposed": ("exp1_case1", {}),
    "proposed_et": ("exp2_proposed_et", {}),
    "fsmc_do1": ("exp1_case1", {"controller": {"kind": "fsmc"}, "observer": {"kind": "do1"}}),
    "fc_do2": ("exp1_case1", {"controller": {"kind": "fc"}, "observer": {"kind": "do2"}}),
    "nath_et": ("exp2_nath", {}),
}
"""Scheme -> (shipped scenario of its gains and step, overrides)."""

REFERENCES = {
    "circle": {"kind": "unicycle", "v": {"constant": 0.7}, "omega": {"constant": 0.6}},
    "figure_eight": {"kind": "figure_eight"},
    "waypoints": None,  # the shipped waypoint course
    "line": {"kind": "line", "speed": 0.7},
}
WHEEL_LIMIT = {"kind": "limited", "wheel_speed_max": 30.0}
PLANTS = {
    "kinematic": {},
    "saturated": {"actuator": WHEEL_LIMIT},
    "noisy": {"sensor": {"kind": "noisy", "noise_std": [0.005, 0.005, 0.002], "seed": 1}},
    "dynamic": {"actuator": WHEEL_LIMIT, "plant": {"kind": "dynamic"}},
    "mujoco": {"plant": {"kind": "mujoco"}},
    "mujoco_limited": {"actuator": WHEEL_LIMIT | {"wheel_speed_max": 20.0},
                       "plant": {"kind": "mujoco"}},
}
OFFSET = (-0.3, -0.3)
"""Start of every run relative to the reference's start (m, in its frame), at rest."""


def scenario(scheme: str, ref: str, plant: str) -> Scenario:
    """The study's scenario for one cell."""
    name, overrides = SCHEMES[scheme]
    sc = load_scenario(name)
    if overrides:
        sc = sc.replace(**overrides)
    if REFERENCES[ref] is None:
        sc = sc.replace(reference=dataclasses.asdict(load_scenario(ref).reference))
    else:
        sc = sc.replace(reference=REFERENCES[ref])
    x0, y0, th0 = (float(v) for v in sc.reference.sample(np.array([0.0]))[0, :3])
    c, s = math.cos(th0), math.sin(th0)
    pose = [x0 + c * OFFSET[0] - s * OFFSET[1], y0 + s * OFFSET[0] + c * OFFSET[1], th0]
    return sc.replace(**{"robot.initial_pose": pose, "name": f"{scheme}/{ref}/{plant}",
                         "simulation.duration": 60.0}, **PLANTS[plant])


def row(scheme: str, ref: str, plant: str) -> dict:
    """One cell: status, steady-state position error, IAE, energy, transmissions, saturation."""
    sc = scenario(scheme, ref, plant)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(sc)
    m = run_metrics(res, sc.metrics)
    return {"scheme": scheme, "reference": ref, "plant": plant, "status": res.status,
            "position_error": (m["position_error"] if res.finished and m["position_error"]
                               is not None else math.nan),
            "iae": m["iae"], "energy": m["energy"], "energy_applied": m["energy_applied"],
            "transmissions": m["transmissions"], "saturated_fraction": m["saturated_fraction"],
            "peak_v": m["peak_v"], "steps": len(res.t),
            "seconds": time.perf_counter() - t0}


def plants_available() -> list[str]:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return [p for p in PLANTS if not p.startswith("mujoco")]
    return list(PLANTS)


def verdicts(rows: list[dict]) -> list[str]:
    """The article's conclusions, each counted over the settings where it can be judged."""
    cell = {(r["scheme"], r["reference"], r["plant"]): r for r in rows}
    settings = sorted({(r["reference"], r["plant"]) for r in rows})

    def err(s, rp):
        r = cell[(s, *rp)]
        return r["position_error"] if r["status"] == "ok" else math.inf

    out = []
    best = [rp for rp in settings
            if err("proposed", rp) < min(err("fsmc_do1", rp), err("fc_do2", rp))]
    out.append(("The proposed controller is more accurate than FSMC + Do1 and FC + Do2 "
                "(Section 4.1)", best))
    et = [rp for rp in settings if err("proposed_et", rp) < err("nath_et", rp)]
    out.append(("The proposed event-triggered controller is more accurate than Nath et al.'s "
                "(Section 4.2)", et))
    fewer = [rp for rp in settings if cell[("proposed_et", *rp)]["status"] == "ok"
             and cell[("proposed_et", *rp)]["transmissions"]
             < 0.5 * cell[("proposed_et", *rp)]["steps"]]
    out.append(("Event triggering sends fewer than half the samples of continuous control at "
                "the same step (and tracks: status ok)", fewer))
    ok = [rp for rp in settings if cell[("proposed", *rp)]["status"] == "ok"]
    out.append(("The proposed controller tracks (status ok: finished, inside Remark 8's set, "
                "observer sane)", ok))
    lines = []
    for text, where in out:
        names = ", ".join(f"{r}/{p}" for r, p in where)
        lines.append(f"- **{text}**: holds in {len(where)} of {len(settings)} settings"
                     + (f" ({names})" if 0 < len(where) < len(settings) else "") + ".")
    return lines


def _figure(rows: list[dict], path: Path) -> None:
    """Steady-state position error of each scheme on each reference, one panel per plant
    (double column, :mod:`etsmc.plots`' journal style)."""
    from etsmc import plots

    with plots.plt.rc_context(plots.RC):
        plots.save(_draw(plots, rows), path)


def _draw(plots, rows: list[dict]):
    plants = list(dict.fromkeys(r["plant"] for r in rows))
    refs = list(dict.fromkeys(r["reference"] for r in rows))
    schemes = list(SCHEMES)
    fig, axes = plots.panel_row(len(plants), (0.6 + 2.4 * len(plants), 2.9), sharey=True)
    for ax, plant in zip(axes, plants, strict=True):
        grid = np.full((len(schemes), len(refs)), np.nan)
        for r in rows:
            if r["plant"] == plant and r["status"] == "ok":
                grid[schemes.index(r["scheme"]), refs.index(r["reference"])] = math.log10(
                    max(r["position_error"], 1e-9))
        im = ax.imshow(grid, vmin=-6, vmax=1, cmap="viridis_r", aspect="auto")
        ax.set_xticks(range(len(refs)), refs, rotation=30, ha="right")
        ax.set_yticks(range(len(schemes)), schemes)
        ax.set_title(f"plant: {plant}")
        for i in range(len(schemes)):
            for j in range(len(refs)):
                if np.isnan(grid[i, j]):
                    ax.text(j, i, "x", ha="center", va="center", color="#D55E00")
    fig.colorbar(im, ax=axes, label=r"$\log_{10}$ steady-state position error (m); x: not ok")
    plots.set_title(fig, "Generalisation: each scheme on each reference and plant")
    return fig


def generalization(out: Path, log: Callable[[str], None] = print) -> Path:
    """Run the study (module docstring); returns the Markdown report's path."""
    directory = Path(out) / "studies"
    directory.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    for plant in plants_available():
        for ref in REFERENCES:
            for scheme in SCHEMES:
                rows.append(row(scheme, ref, plant))
        log(f"  generalization: {plant} done ({time.perf_counter() - t0:.0f} s)")
    write_text_atomic(directory / "generalization.csv", csv_text(rows))
    _figure(rows, directory / "generalization.png")
    keys = ("scheme", "reference", "plant", "status", "position_error", "iae", "energy",
            "energy_applied", "transmissions", "saturated_fraction", "peak_v")
    table = markdown_rows(rows, list(keys))
    missing = [p for p in PLANTS if p not in plants_available()]
    text = ("# Generalisation: the article's schemes outside its world\n\n"
            "Command: `etsmc study generalization --out DIR`. " + __doc__.split("\n\n")[1]
            .replace("\n", " ") + " Every column is a metric of `etsmc.metrics` (definitions in the "
            "documentation's metric table): position_error over t >= 30 s, for runs that "
            "finished; iae: IAE of E_x plus IAE of E_y; energy (4.9) of the commanded and the "
            "applied command; transmissions: events; saturated_fraction: the share of steps "
            "whose applied command differs from the commanded one; peak_v: the largest "
            "commanded |v| (m/s)."
            + (f" Not run here: {', '.join(missing)} (install the extra)." if missing else "")
            + f"\n\n{len(rows)} runs in {time.perf_counter() - t0:.0f} s.\n\n## Verdicts\n\n"
            + "\n".join(verdicts(rows)) + "\n\n![Steady-state error per setting]"
            "(generalization.png)\n\n## Every run\n\n" + table)
    path = directory / "generalization.md"
    write_text_atomic(path, text)
    return path
