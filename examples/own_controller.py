"""Your own controller, defined in a script, run by etsmc without installing anything.

``python examples/own_controller.py`` defines a tracking controller in plain Python (no numba),
registers it as the kind ``"my_pd"``, and runs it where etsmc's own controllers run: a
simulation of the article's Experiment 1 scenario (``etsmc.simulate``), the metrics, the
theory checks (``etsmc.check``), a small Monte Carlo batch, and the robot loop
(``etsmc.Tracker``). Plain-Python kernels run in etsmc's Python driver (the same loop, run by
Python: slower than the compiled one, and said so once). Decorate the kernels with
``etsmc._kernel.kernel`` (numba) to run in the compiled loop instead.

The contract is in ``docs/extending.md``; ``check_component`` checks a class against it.
"""

from __future__ import annotations

import math
import warnings
from typing import ClassVar, Literal

import numpy as np
from pydantic.dataclasses import dataclass

import etsmc
from etsmc.components import check_component, register
from etsmc.components.contract import Context, layout
from etsmc.params import STRICT, Positive
from etsmc.reference import REF

L = layout("MyPD", "k_x", "k_y", "k_theta")
"""The named offsets of the packed gains: the kernels read ``p[L.k_x]``."""


def my_pd_compute(p, x, t, dt, E, ref, d_hat):
    """``v = v_r cos E_theta + k_x E_x``, ``omega = omega_r + k_y v_r E_y + k_theta sin E_theta``,
    less the observer's estimate: the command, the logged "sliding variable", the state."""
    vr, wr = ref[REF.v_r], ref[REF.omega_r]
    v = vr * math.cos(E[2]) + p[L.k_x] * E[0]
    w = wr + p[L.k_y] * vr * E[1] + p[L.k_theta] * math.sin(E[2])
    return (v - d_hat[0], w - d_hat[1]), (E[0], E[2]), x


def my_pd_surface(p, x, E, ref):
    return E[0], E[2]


@register
@dataclass(frozen=True, config=STRICT)
class MyPD:
    """A proportional tracking law (the record: its fields are its gains)."""

    kind: Literal["my_pd"] = "my_pd"
    k_x: Positive = 2.0
    """Gain of E_x, 1/s."""
    k_y: Positive = 4.0
    """Gain of E_y, 1/m^2."""
    k_theta: Positive = 3.0
    """Gain of sin(E_theta), 1/s."""

    name: ClassVar[str] = "my_pd"
    role: ClassVar[str] = "controller"
    layout: ClassVar = L
    compiled: ClassVar[bool] = False  # plain Python kernels: the Python driver runs them

    def pack(self, ctx: Context) -> np.ndarray:
        return np.array([self.k_x, self.k_y, self.k_theta], dtype=np.float64)

    def initial_state(self, ctx: Context) -> np.ndarray:
        return np.zeros(0)

    compute = staticmethod(my_pd_compute)
    surface = staticmethod(my_pd_surface)


def main(duration: float = 10.0) -> dict:
    check_component(MyPD)  # the contract, checked: a one-line error names what is wrong
    sc = etsmc.load_scenario("exp1_case1").replace(**{
        "controller": {"kind": "my_pd", "k_x": 2.0}, "simulation.duration": duration,
        "metrics.steady_start": duration / 2})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the Python-driver note and the theory warnings
        res = etsmc.simulate(sc)
    metrics = etsmc.metrics.run_metrics(res, sc.metrics)
    report = etsmc.check(sc)  # the article's conditions for the parts it has theory for

    from etsmc.montecarlo import run_batch

    study = sc.replace(montecarlo={"vary": [{"key": "robot.initial_pose", "dist": "disc_pose",
                                             "radius": 0.5, "low": -0.5, "high": 0.5}]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, rows = run_batch(study.model_dump_json(), 0, 3, 0)

    tracker = etsmc.Tracker.from_scenario(sc)
    cmd = tracker.step(0.0, tuple(sc.robot.initial_pose))
    out = {"status": res.status, "position_error": metrics["position_error"],
           "iae_x": metrics["iae_x"], "violated": [r.key for r in report.violated],
           "batch_runs": len(rows), "first_command": [cmd.v, cmd.omega]}
    print(out)
    return out


if __name__ == "__main__":
    main()
