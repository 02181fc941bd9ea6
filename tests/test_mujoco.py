"""The MuJoCo plant (etsmc.plants.mujoco): the shipped model, the interface, bad input, and
Experiment 1 Case 1 run through it by a Python-stepped driver, against the kinematic plant.

``python tests/test_mujoco.py`` prints the measurements that docs/mujoco.md quotes.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import pydantic  # noqa: E402

from etsmc.config import load_scenario  # noqa: E402
from etsmc.engine import run_stepped  # noqa: E402
from etsmc.plants.mujoco import (  # noqa: E402
    EXTRA_MESSAGE,
    MujocoPlant,
    MujocoPlantSpec,
    PlantError,
    model_path,
)
from etsmc.simulate import build_loop, simulate  # noqa: E402

HIGH, LOW = 1.5, 0.05
"""Friction coefficients of the two comparisons."""
STEADY = 30.0
"""s, start of the steady-state window (Experiment 1's ``metrics.steady_start``)."""


class Recorded:
    """The plant as :func:`etsmc.engine.run_stepped` sees it, recording after each step the
    chassis and wheel-odometry speeds and the wall time of ``step``; ``velocity`` is the speed
    it starts with (``None``: at rest)."""

    def __init__(self, plant: MujocoPlant, n: int, velocity=None):
        self.plant, self.velocity, self.spent, self.steps = plant, velocity, 0.0, 0
        self.log = {key: np.full(n, np.nan) for key in
                    ("v_body", "v_lat", "omega_body", "v_odom", "omega_odom")}

    def reset(self, q0) -> None:
        self.plant.reset(q0, velocity=self.velocity)

    def pose(self):
        return self.plant.pose()

    def step(self, V, d, dt: float) -> None:
        start = time.perf_counter()
        self.plant.step(V, d, dt)
        self.spent += time.perf_counter() - start
        self.steps += 1
        k = self.steps
        (self.log["v_body"][k], self.log["v_lat"][k],
         self.log["omega_body"][k]) = self.plant.body_velocity()
        self.log["v_odom"][k], self.log["omega_odom"][k] = self.plant.odometry_velocity()


def run_mujoco(scenario, spec: MujocoPlantSpec, moving: bool = False) -> dict:
    """Run ``scenario``'s loop through the MuJoCo plant of ``spec`` with the Python-stepped
    driver :func:`etsmc.engine.run_stepped` (the engine's order of operations, the plant's
    ``step`` in place of the compiled integration; the disturbance held over each control
    period, where the kinematic plant's RK4 samples it at the stage times).

    Returns ``t, q, E, V`` (time first, as in :class:`etsmc.result.Result`; ``E`` the true
    error), ``v_body`` / ``v_odom`` (chassis forward speed and the wheels' no-slip speed after
    each step, m/s), ``omega_body`` / ``omega_odom`` (rad/s), ``v_lat`` (sideways chassis speed,
    m/s), ``us_per_step`` (wall time of ``plant.step`` per control period, microseconds),
    ``last`` (instants logged), ``status`` (the result's: ``"diverged"`` when ``|E_x|`` or
    ``|E_y|`` passed the scenario's ``max_error``) and ``saturated_steps``.
    """
    loop = build_loop(scenario)
    n = loop.n_steps + 1
    plant = MujocoPlant.from_spec(spec, loop.dt)
    rec = Recorded(plant, n, tuple(float(v) for v in loop.ref[0, 3:5]) if moving else None)
    res = run_stepped(loop, rec)
    last = len(res.t)
    out = {"t": np.arange(n) * loop.dt, "last": last, "status": res.status,
           "us_per_step": rec.spent / max(rec.steps, 1) * 1e6,
           "saturated_steps": plant.saturated_steps, **rec.log}
    for key in ("q", "E", "V"):
        full = np.full((n, getattr(res, key).shape[1]), np.nan)
        full[:last] = getattr(res, key)
        out[key] = full
    return out


def on_reference(duration: float | None = None):
    """Experiment 1 Case 1 started on the reference (``q(0) = q_r(0) = 0``; the plant also starts
    at the reference's speed): the article's circle, disturbance (4.7) and gains, without the
    initial error that a plant with finite acceleration cannot follow (see
    :func:`test_experiment1_initial_error_is_beyond_the_motors`)."""
    sc = load_scenario("exp1_case1").replace(**{"robot.initial_pose": (0.0, 0.0, 0.0)})
    if duration is not None:
        sc = sc.replace(**{"simulation.duration": duration})
    return sc


def compare(duration: float | None = None) -> dict:
    """:func:`on_reference` on the kinematic plant and on the MuJoCo plant at both frictions."""
    sc = on_reference(duration)
    kin = simulate(sc)
    runs = {"kinematic": {"t": kin.t, "q": kin.q, "E": kin.E, "V": kin.V}}
    for mu in (HIGH, LOW):
        runs[mu] = run_mujoco(sc, MujocoPlantSpec(friction=mu), moving=True)
    return runs


def summary(runs: dict) -> dict:
    """Numbers the tests check and docs/mujoco.md reports (a diverged run's up to its stop)."""
    kin = runs["kinematic"]
    rows = {}
    for key, run in runs.items():
        n = len(run["t"]) if key == "kinematic" else run["last"]
        t, E = kin["t"][:n], run["E"][:n]
        steady = t >= STEADY
        row = {"status": run.get("status", "ok"), "t_end": float(t[-1]),
               "ss_E": tuple(float(v) for v in np.abs(E[steady]).max(0)) if steady.any()
               else None, "peak_V": float(np.abs(run["V"][:n, 0]).max())}
        if key != "kinematic":
            dev = np.hypot(*(run["q"][:n, :2] - kin["q"][:n, :2]).T)
            row["dev_max"] = float(dev.max())
            row["slip_v"] = float(np.nanmax(np.abs(run["v_odom"] - run["v_body"])[:n]))
            row["slip_lat"] = float(np.nanmax(np.abs(run["v_lat"])[:n]))
            row["us_per_step"] = run["us_per_step"]
            row["saturated"] = run["saturated_steps"]
        rows[key] = row
    return rows


@pytest.fixture(scope="module")
def measured() -> dict:
    return summary(compare())


# -- the shipped model and the interface ---------------------------------------------------------

def test_shipped_model_values():
    plant = MujocoPlant.from_spec(MujocoPlantSpec(), 0.01)
    m = plant.model
    assert plant.wheel_radius == pytest.approx(0.05)
    assert plant.track_width == pytest.approx(0.30)
    assert m.body_subtreemass[1] == pytest.approx(3.0)
    assert (plant.timestep, plant.substeps, plant.kv) == (pytest.approx(0.001), 10, 1.0)
    assert model_path(MujocoPlantSpec()).name == "diffdrive.xml"


def test_overrides_reach_the_model():
    plant = MujocoPlant.from_spec(MujocoPlantSpec(friction=0.3, timestep=0.002, kv=2.5,
                                                  wheel_speed_limit=40.0, torque_limit=0.5), 0.01)
    m = plant.model
    rubbing = m.geom_condim > 1
    assert np.all(m.geom_friction[rubbing, 0] == 0.3)
    assert np.all(m.geom_friction[~rubbing, 0] == 0.0)  # the casters stay frictionless
    assert (plant.timestep, plant.substeps, plant.kv) == (pytest.approx(0.002), 5, 2.5)
    assert np.all(m.actuator_ctrlrange == [-40.0, 40.0])
    assert np.all(m.actuator_biasprm[:, 2] == -2.5)
    assert np.all(m.actuator_forcerange == [-0.5, 0.5])


def test_timestep_that_does_not_divide_the_period_is_shortened():
    plant = MujocoPlant.from_spec(MujocoPlantSpec(timestep=0.001), 0.0025)
    assert plant.substeps == 3
    assert plant.timestep == pytest.approx(0.0025 / 3)
    start = plant.data.time
    plant.step((0.0, 0.0), (0.0, 0.0), 0.0025)
    assert plant.data.time - start == pytest.approx(0.0025)


def test_wheel_setpoints_are_the_inverse_kinematics_of_v_plus_d():
    plant = MujocoPlant.from_spec(MujocoPlantSpec(), 0.01)
    wl, wr = plant.wheel_setpoints((0.5, 0.4), (0.1, -0.2))
    r, L = 0.05, 0.30
    assert wr == pytest.approx((0.6 + 0.2 * L / 2) / r)
    assert wl == pytest.approx((0.6 - 0.2 * L / 2) / r)
    # and the robot moves with V + d: the disturbance is a wheel-speed offset
    plant.reset((0.0, 0.0, 0.0))
    for _ in range(200):
        plant.step((0.3, 0.0), (0.1, 0.0), 0.01)
    v, v_lat, omega = plant.body_velocity()
    assert v == pytest.approx(0.4, abs=2e-3)
    assert abs(v_lat) < 1e-4 and abs(omega) < 1e-4


def test_reset_pose_and_unwrapped_heading():
    plant = MujocoPlant.from_spec(MujocoPlantSpec(), 0.01)
    plant.reset((1.0, -2.0, 3.0))
    assert plant.pose() == pytest.approx((1.0, -2.0, 3.0))
    for _ in range(600):  # spin in place for 6 s at 2 rad/s: about two turns
        plant.step((0.0, 2.0), (0.0, 0.0), 0.01)
    x, y, theta = plant.pose()
    assert theta > 3.0 + 2 * math.pi + 2.0  # past +pi several times, never wrapped back
    assert theta == pytest.approx(3.0 + 12.0, rel=0.05)  # 2 rad/s for 6 s, less the scrub
    assert math.hypot(x - 1.0, y + 2.0) < 0.01  # turning in place


def test_state_and_restore_reproduce_a_step():
    plant = MujocoPlant.from_spec(MujocoPlantSpec(), 0.01)
    for _ in range(50):
        plant.step((0.5, 0.5), (0.0, 0.0), 0.01)
    snap = plant.state()
    for _ in range(20):
        plant.step((1.0, -1.0), (0.0, 0.0), 0.01)
    first = plant.pose()
    plant.restore(snap)
    for _ in range(20):
        plant.step((1.0, -1.0), (0.0, 0.0), 0.01)
    assert plant.pose() == first


# -- bad input ---------------------------------------------------------------------------------

def test_mjcf_that_mujoco_refuses_is_one_line_naming_the_file(tmp_path):
    bad = tmp_path / "robot.xml"
    bad.write_text('<mujoco><worldbody><geom type="boxx"/></worldbody></mujoco>')
    with pytest.raises(PlantError) as err:
        MujocoPlant.from_spec(MujocoPlantSpec(model=str(bad)), 0.01)
    msg = str(err.value)
    assert "\n" not in msg and str(bad) in msg and "MuJoCo refused" in msg and "boxx" in msg
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize(("text", "needle"), [
    ("<mujoco><worldbody><geom type='box'</worldbody></mujoco>", "MuJoCo refused"),
    ("<mujoco><worldbody><geom type='plane' size='1 1 1'/></worldbody></mujoco>",
     "no body named 'chassis'"),
    ("<mujoco><worldbody><body name='chassis'><geom size='0.1'/></body></worldbody></mujoco>",
     "no free joint"),
])
def test_unusable_mjcf_files(tmp_path, text, needle):
    path = tmp_path / "m.xml"
    path.write_text(text)
    with pytest.raises(PlantError, match=needle) as err:
        MujocoPlant.from_spec(MujocoPlantSpec(model=str(path)), 0.01)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_model_without_a_wheel_actuator(tmp_path):
    text = model_path(MujocoPlantSpec()).read_text()
    cut = text[:text.index("<actuator>")] + "</mujoco>\n"
    path = tmp_path / "noact.xml"
    path.write_text(cut)
    with pytest.raises(PlantError, match="no velocity actuator 'wheel_left'"):
        MujocoPlant.from_spec(MujocoPlantSpec(model=str(path)), 0.01)


def test_missing_file(tmp_path):
    with pytest.raises(PlantError, match="MJCF file not found") as err:
        MujocoPlant.from_spec(MujocoPlantSpec(model=str(tmp_path / "nope.xml")), 0.01)
    assert "nope.xml" in str(err.value)


def test_without_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    with pytest.raises(PlantError) as err:
        MujocoPlant.from_spec(MujocoPlantSpec(), 0.01)
    assert str(err.value) == EXTRA_MESSAGE


@pytest.mark.parametrize("kwargs", [{"friction": -1.0}, {"friction": "1.5"}, {"kv": 0.0},
                                    {"timestep": 0.1}, {"kind": "kinematic"}, {"mass": 3.0},
                                    {"friction": float("nan")}])
def test_spec_is_strict(kwargs):
    with pytest.raises(pydantic.ValidationError):
        MujocoPlantSpec(**kwargs)


# -- Experiment 1 Case 1 through the plant --------------------------------------------------------

def test_high_friction_tracks_like_the_kinematic_plant(measured):
    kin, mj = measured["kinematic"], measured[HIGH]
    assert mj["status"] == "ok" and kin["ss_E"][0] < 1e-4  # against a plant that tracks
    # measured (docs/mujoco.md): steady-state |E| 2.2e-3 m, 1.7e-3 m, 1.0e-3 rad (kinematic:
    # 3.6e-5 m, 2.7e-5 m, 1.1e-4 rad); the wheels lag their set-points (a torque kv (omega_set - omega) needs an error)
    # and their two-point contacts scrub in turns (yaw rate 0.6 % below the wheels' no-slip rate),
    # which the loop sees as a disturbance; tolerances at 2.5x the measurement
    assert max(mj["ss_E"][:2]) < 5e-3 and mj["ss_E"][2] < 2.5e-3
    # measured: the paths differ by at most 2.7 mm over the 60 s
    assert mj["dev_max"] < 0.01
    # measured: the wheels roll: odometry and chassis speeds agree to 15 mm/s (the first steps,
    # as the wheels take up the commands), the chassis moves sideways at most 1.9 mm/s
    assert mj["slip_v"] < 0.05 and mj["slip_lat"] < 0.01
    assert mj["saturated"] == 0


def test_low_friction_slides_out_of_the_circle_and_loses_the_track(measured):
    mj_hi, mj_lo = measured[HIGH], measured[LOW]
    # at friction 0.05 the wheels grip with at most 0.05 g x 79 % of the weight = 0.39 m/s^2,
    # less than the circle's centripetal acceleration v_r omega_r = 0.42 m/s^2: the robot slides
    # outwards, the loop asks ever more of wheels that spin at their limit (measured: sideways
    # 1.95 m/s, odometry 8.8 m/s off the chassis, the set-points clipped in 5966 of 6000 steps)
    # and the robot ends 15 m from the reference
    assert mj_lo["slip_lat"] > 0.1 > 10 * mj_hi["slip_lat"]
    assert mj_lo["slip_v"] > 1.0 and mj_lo["saturated"] > 1000
    assert min(mj_lo["ss_E"][:2]) > 1.0


def test_experiment1_initial_error_is_beyond_the_motors():
    """Experiment 1 Case 1 as printed, from rest 1.41 m off the reference: the controller asks
    v = 5.8 m/s at once (0 to 5.8 m/s in one 10 ms step); the motors give at most 6.7 m/s^2 and
    saturate together, which leaves no torque to steer, the observer takes the lag for a
    disturbance and winds up, and the loop diverges (the kinematic plant converges)."""
    sc = load_scenario("exp1_case1").replace(**{"simulation.duration": 15.0})
    kin = simulate(sc)
    run = run_mujoco(sc, MujocoPlantSpec(friction=HIGH))
    assert np.abs(kin.E[-1, :2]).max() < 1e-3
    assert run["status"] == "diverged" or np.abs(run["E"][run["last"] - 1, :2]).max() > 1.0


def test_cost_per_step_is_measured(measured):
    us = measured[HIGH]["us_per_step"]
    assert 0.0 < us < 5000.0  # 10 MuJoCo steps of a 6-geom model: about 100 us here


if __name__ == "__main__":  # the numbers of docs/mujoco.md
    for key, row in summary(compare()).items():
        print(key, row)
