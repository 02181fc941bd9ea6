"""Latency of the online tracker: ``python benchmarks/latency.py`` (``--quick`` for fewer steps).

Times :meth:`etsmc.online.Tracker.step` from Python, one call at a time (``perf_counter_ns``
around each call), in a closed loop on the kinematic plant (the plant step is not timed), after
a warm-up that compiles or loads every kernel. Prints the median and the 99th percentile in
microseconds for the proposed controller with its observer and every-step trigger (the target:
under 50 us, so that a 1 kHz loop keeps most of its period) and for the event-triggered and
Nath et al.'s combinations, then where the time of one step goes: each part of ``step`` timed
alone over the same inputs, and the compiled loop's own cost per instant (``etsmc.engine.run``
over the whole run, divided by its instants).

Then a robot's timestamps: ``step`` at ``t > 30`` s on references whose ``omega_r`` varies in
time (a unicycle with sinusoidal ``v_r``, ``omega_r``; the polyline and the waypoint course),
on the grid ``t_k = k dt`` (a row of the scenario's table) and jittered,
``t_k = k dt + U(-0.3 dt, 0.3 dt)`` (the reference evaluated at ``t_k``), the robot a kinematic
unicycle driven by the commands (not timed). The machine is printed first.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time

import numpy as np

import etsmc
from etsmc.dispatch import observer_commit, plant_step
from etsmc.engine import control_step, disturbance_table, run
from etsmc.online import Command, Tracker, _time, _vector
from etsmc.simulate import build_loop

TARGET_US = 50.0
SCENARIOS = ("exp1_case1", "exp2_proposed_et", "exp2_nath")
JITTER = 0.3
"""Timestamp jitter, a fraction of dt."""
START = 30.0
"""First timed instant, s."""
VARYING = {
    "unicycle (sinusoidal v_r, omega_r)": {
        "v": {"constant": 0.5, "sinusoids": [{"amplitude": 0.1, "frequency": 0.2}]},
        "omega": {"constant": 0.4, "sinusoids": [{"amplitude": 0.2, "frequency": 0.3}]}},
    "polyline (rectangle, clothoid corners)": {
        "kind": "polyline", "points": [[0, 0], [4, 0], [4, 3], [0, 3]], "speed": 0.4,
        "radius": 0.5, "transition": 0.4, "closed": True},
    "waypoints (shipped course)": None,
}
"""References with a time-varying omega_r (``None``: the shipped ``waypoints`` scenario's)."""


def quantiles(ns: list[int]) -> tuple[float, float]:
    """Median and 99th percentile, us."""
    a = np.array(ns, dtype=float) / 1e3
    return float(np.median(a)), float(np.percentile(a, 99))


def step_latency(name: str, steps: int) -> tuple[float, float, int]:
    """Per-call times of ``Tracker.step`` over ``steps`` instants of scenario ``name``."""
    sc = etsmc.load_scenario(name)
    lp = build_loop(sc)
    dist, kc = disturbance_table(lp), lp.kernel_codes()
    scratch = np.empty((len(lp.tableau.b), 5))
    tr = Tracker.from_scenario(sc)
    n = lp.n_steps + 1
    times: list[int] = []
    clock = time.perf_counter_ns
    while len(times) < steps + 200:
        tr.reset()
        xp = lp.plant_state()
        for k in range(n):
            q = (float(xp[0]), float(xp[1]), float(xp[2]))
            t0 = clock()
            c = tr.step(k * lp.dt, q)
            times.append(clock() - t0)
            plant_step(kc[7], lp.plant_p, xp, (c.v, c.omega), lp.dt, lp.tableau.a, lp.tableau.b,
                       dist, k, scratch)
            if len(times) >= steps + 200:
                break
    med, p99 = quantiles(times[200:])  # the first 200 calls are the warm-up
    return med, p99, len(times) - 200


def machine() -> str:
    """The machine, as the timings should be quoted with."""
    cores = os.cpu_count()
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return (f"{platform.processor() or platform.machine()}, {cores} cores (shared with other "
            f"work: load average {load}; wall-clock times grow with it), "
            f"{platform.python_implementation()} {platform.python_version()}, numpy "
            f"{np.__version__}")


def timestamp_latency(table, steps: int, jitter: float, seed: int = 0) -> tuple[float, float]:
    """Median and 99th percentile of ``Tracker.step`` (us) over ``steps`` instants from
    :data:`START` on the reference ``table`` (``None``: the shipped waypoint course), at
    ``k dt + U(-jitter dt, jitter dt)``."""
    base = etsmc.load_scenario("waypoints" if table is None else "exp1_case1")
    dt = base.simulation.dt
    duration = START + (steps + 300) * dt
    changes = {"simulation.duration": duration}
    if table is not None:
        changes["reference"] = table
    else:
        changes["reference.closed"] = True
    sc = base.replace(**changes)
    tr = Tracker.from_scenario(sc)
    rng = np.random.default_rng(seed)
    k0 = int(round(START / dt))
    q = tuple(sc.reference.sample(np.array([START]))[0, :3].tolist())
    times: list[int] = []
    clock = time.perf_counter_ns
    t_prev, v, w = k0 * dt, 0.0, 0.0
    for k in range(k0, k0 + steps + 200):
        t = k * dt + (rng.uniform(-jitter, jitter) * dt if jitter else 0.0)
        h = t - t_prev  # the robot drove the last command since t_prev
        q = (q[0] + h * v * math.cos(q[2]), q[1] + h * v * math.sin(q[2]), q[2] + h * w)
        t0 = clock()
        command = tr.step(t, q)
        times.append(clock() - t0)
        t_prev, v, w = t, command.v, command.omega
    return quantiles(times[200:])


def parts(repeat: int) -> list[tuple[str, float]]:
    """Median time of each part of one ``step`` (exp1_case1, mid-run inputs), us."""
    sc = etsmc.load_scenario("exp1_case1")
    tr = Tracker.from_scenario(sc)
    q = (-1.0, -1.0, 0.0)
    for k in range(100):
        tr.step(k * 0.01, q)
    p, t, k = tr.parts, 1.0, tr.steps
    r_k = p.ref_row(t, None)
    ws, x, z, w, wa = tr._states
    args = (k, t, p.dt, q, r_k, (0.0, 0.0), (0.0, 0.0, 0.0), False, tr._mem, tr._kc, p.params,
            (ws, x, z, tr._z_next, w, wa), p.delay, p.max_error, tr._pend, tr._pend_flag, 0,
            tr._logs, tr._flags, True)
    Vo = (0.7, 0.6)
    rows = tr._rows

    def read_back():
        s, dh, E = rows["s"].tolist(), rows["d_hat"].tolist(), rows["E_meas"].tolist()
        return Command(0.0, 0.0, bool(tr._flags[0][0]), (s[0], s[1]), (dh[0], dh[1]),
                       (E[0], E[1], E[2]), bool(tr._flags[1][0]), None)

    clock = time.perf_counter_ns
    out = []
    for label, fn in (
            ("check t and pose (one-line errors)", lambda: (_time(t), _vector(q, 3, "pose"))),
            ("reference row from the scenario's table", lambda: p.ref_row(t, None)),
            ("control_step (compiled; call from Python)", lambda: control_step(*args)),
            ("observer_commit (compiled; call from Python)",
             lambda: observer_commit(tr._oc, tr._po, tr._z_next, Vo, p.dt)),
            ("read the logged row back into a Command", read_back)):
        ns = []
        for _ in range(repeat):
            t0 = clock()
            fn()
            ns.append(clock() - t0)
        out.append((label, statistics.median(ns) / 1e3))
    lp = build_loop(sc)
    run(lp)
    t0 = time.perf_counter()
    for _ in range(5):
        run(lp)
    own = (time.perf_counter() - t0) / 5 / (lp.n_steps + 1) * 1e6
    out.insert(3, ("  of which computing (engine.run's whole instant, plant too)", own))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2,000 timed steps instead of 30,000")
    a = ap.parse_args()
    steps = 2_000 if a.quick else 30_000
    print(f"machine: {machine()}\n")
    print(f"Tracker.step from Python, closed loop on the kinematic plant, {steps} timed steps "
          "after warm-up:")
    for name in SCENARIOS:
        sc = etsmc.load_scenario(name)
        combo = f"{sc.controller.kind} + {sc.observer.kind} + {sc.trigger.kind}"
        med, p99, _ = step_latency(name, steps)
        verdict = ""
        if name == "exp1_case1":
            budget = med
            verdict = ("  target < 50 us: " + ("meets target" if p99 < TARGET_US else
                                                "misses target"))
        print(f"  {name:18s} {combo:34s} median {med:5.1f} us  p99 {p99:5.1f} us{verdict}")
    print("\nwhere the time of one step goes (exp1_case1, median of each part alone):")
    total = 0.0
    for label, us in parts(5_000 if a.quick else 50_000):
        if not label.startswith("  "):
            total += us
        print(f"  {label:60s} {us:6.2f} us")
    print(f"  {'sum of the parts':60s} {total:6.2f} us")
    print(f"\nat 1 kHz the proposed controller's median step leaves {100 - budget / 10:.1f} % of "
          "the 1 ms period")
    n = 2_000 if a.quick else 10_000
    print(f"\nrobot timestamps: Tracker.step at t >= {START:g} s, {n} timed steps, on the grid and "
          f"jittered by U(-{JITTER:g} dt, {JITTER:g} dt) (the reference evaluated there):")
    for label, table in VARYING.items():
        cells = []
        for jitter in (0.0, JITTER):
            med, p99 = timestamp_latency(table, n, jitter)
            cells.append(f"{'jittered' if jitter else 'grid':8s} median {med:5.1f} us  p99 "
                         f"{p99:6.1f} us")
        print(f"  {label:40s} " + "   ".join(cells))


if __name__ == "__main__":
    main()
