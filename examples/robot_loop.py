"""Drive a simulated robot through the online API at a fixed real-time rate.

    python examples/robot_loop.py                      # MuJoCo robot if installed, 10 s
    python examples/robot_loop.py --scenario exp1_case1 --duration 5

The loop is what a real robot runs: at each tick of a fixed-rate clock, read the odometry, call
``Tracker.step``, send the velocity command, sleep until the next tick. Here the robot is
simulated: the MuJoCo plant (``pip install 'etsmc[mujoco]'``, scenario ``mujoco_circle``) or,
without MuJoCo, the kinematic plant (2.1) stepped by the engine's kernel. To run a real robot,
replace :class:`SimulatedRobot` by your odometry and velocity interface (two methods).

Prints the tracking error at the end, the number of missed deadlines and the step latency.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import time

import numpy as np

import etsmc
from etsmc.dispatch import KC
from etsmc.engine import disturbance_table, drivers
from etsmc.simulate import build_loop


class SimulatedRobot:
    """A robot's two interfaces, ``odometry()`` and ``command(v, omega)``, on a simulated plant
    that advances one control period per :meth:`advance` (a real robot's physics advances by
    itself)."""

    def __init__(self, scenario):
        self.sc, self.lp = scenario, build_loop(scenario)
        self.dist = disturbance_table(self.lp)
        self.V = (0.0, 0.0)
        self.k = 0
        if scenario.plant.kind == "mujoco":
            from etsmc.plants.mujoco import MujocoPlant

            self.mj = MujocoPlant.from_spec(scenario.plant, self.lp.dt)
            self.mj.reset(np.asarray(self.lp.q0, dtype=float),
                          velocity=scenario.robot.initial_velocity)
        else:
            self.mj, self.x = None, self.lp.plant_state()
            self.scratch = np.empty((len(self.lp.tableau.b), 5))

    def odometry(self) -> tuple[float, float, float]:
        """The pose ``(x, y, theta)``: a real robot reads its odometry or localisation here."""
        return tuple(self.mj.pose()) if self.mj else (self.x[0], self.x[1], self.x[2])

    def command(self, v: float, omega: float) -> None:
        """Send the velocity command: a real robot publishes it to its motor controller."""
        self.V = (v, omega)

    def advance(self) -> None:
        """One control period of simulated physics with the last command held."""
        d = (float(self.dist[0, self.k, 0]), float(self.dist[1, self.k, 0]))
        if self.mj:
            self.mj.step(self.V, d, self.lp.dt)
        else:
            lp = self.lp
            drivers(*lp.components()).plant_step(
                int(lp.kernel_codes()[KC.plant_step]), lp.plant_p, self.x, self.V, lp.dt,
                lp.tableau.a, lp.tableau.b, self.dist, self.k, self.scratch)
        self.k += 1


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description="Track a scenario's reference in real time.")
    default = "mujoco_circle" if importlib.util.find_spec("mujoco") else "exp1_case1"
    ap.add_argument("--scenario", default=default, help=f"shipped name or path ({default})")
    ap.add_argument("--duration", type=float, default=10.0, help="s of real time (10)")
    ap.add_argument("--save-state", help="write the tracker's state (JSON) here at the end")
    a = ap.parse_args(argv)
    sc = etsmc.load_scenario(a.scenario)
    sc = sc.replace(**{"simulation.duration": min(a.duration, sc.simulation.duration)})
    robot = SimulatedRobot(sc)
    tracker = etsmc.Tracker.from_scenario(sc)
    dt = sc.simulation.dt
    steps = int(round(sc.simulation.duration / dt))
    latency, missed, events = [], 0, 0
    start = time.perf_counter()
    for k in range(steps):
        t = k * dt  # the tick's scheduled time: the controller is designed at period dt
        pose = robot.odometry()
        t0 = time.perf_counter()
        cmd = tracker.step(t, pose)
        latency.append(time.perf_counter() - t0)
        robot.command(cmd.v, cmd.omega)
        events += cmd.sent
        if cmd.warning:
            print(f"t = {t:.2f} s: {cmd.warning}")
        robot.advance()
        wait = start + (k + 1) * dt - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        else:
            missed += 1
    E = cmd.E
    us = np.array(latency) * 1e6
    report = {"scenario": sc.name, "plant": sc.plant.kind, "steps": steps, "dt": dt,
              "events": events, "missed_deadlines": missed,
              "final_error": [round(e, 6) for e in E],
              "step_us_median": round(float(np.median(us)), 1),
              "step_us_p99": round(float(np.percentile(us, 99)), 1)}
    print(json.dumps(report))
    if a.save_state:
        with open(a.save_state, "w") as f:
            json.dump(tracker.state(), f)
    return report


if __name__ == "__main__":
    main()
