"""A physics plant: a differential-drive robot simulated by MuJoCo (``[plant] kind = "mujoco"``).

The shipped model ``diffdrive.xml`` (beside this file; values in its header and in
``docs/mujoco.md``) is a 3 kg robot with wheel radius 0.05 m and track width 0.30 m: a chassis on
a free joint, two wheels on hinge joints driven by velocity actuators, a frictionless rear caster,
a floor plane with friction. Any MJCF file with the same names can replace it (see
:func:`load_model`).

The plant is a self-contained object that any driver steps from Python, once per control period:

.. code-block:: python

    plant = MujocoPlant.from_spec(spec, dt_control)
    plant.reset(q0)              # pose (x, y, theta), the robot at rest on the floor
    q = plant.pose()             # (x, y, theta) of the chassis; theta unwrapped
    plant.step(V, d, dt_control) # command V = (v, omega) and disturbance d = (d_1, d_2), held
    s = plant.state(); plant.restore(s)

**How the command and the disturbance enter.** The kinematic plant (2.1) moves with ``V + d``;
here the same sum is turned into wheel-speed set-points of the velocity actuators, by the
inverse of the differential-drive kinematics::

    omega_R = (v + d_1 + (omega + d_2) L / 2) / r,   omega_L = (v + d_1 - (omega + d_2) L / 2) / r

so the matched disturbance of (2.4) is a disturbance on the commanded body velocities applied as
a wheel-speed offset. What the robot then does (wheel inertia, the actuators' finite gain ``kv``,
traction limited by friction, contact compliance) is MuJoCo's: with enough friction it moves
close to ``V + d``, with too little its wheels slip.

**Time.** MuJoCo runs at its own timestep ``h``; one control period ``dt`` is
``n = ceil(dt / h)`` MuJoCo steps with the set-points held. When ``h`` divides ``dt`` that is
``dt / h`` steps of ``h``; when it does not, the timestep is shortened to ``dt / n`` (never
lengthened: the integration is never coarser than asked), so that a control period is always
covered exactly; :attr:`MujocoPlant.timestep` is the timestep used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass as plain_dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationInfo, model_validator
from pydantic.dataclasses import dataclass

from etsmc.components import register
from etsmc.components.contract import Context
from etsmc.params import STRICT, Positive

MODEL_FILE = "diffdrive.xml"
"""The shipped MJCF model, in this package."""

EXTRA_MESSAGE = "kind = 'mujoco' needs the mujoco extra: pip install 'etsmc[mujoco]'"

WHEELS = ("wheel_left", "wheel_right")
"""Names the model must use: for each wheel a body, a hinge joint and a velocity actuator."""

CHASSIS = "chassis"
"""Name of the chassis body, which must carry the model's free joint."""

SETTLE_TIME = 0.3
"""s: how long the robot settles on the floor, at rest, when the plant is built."""


class PlantError(ValueError):
    """A plant that cannot be built; the message is one line naming the file and the problem."""


@register
@dataclass(frozen=True, config=STRICT)
class MujocoPlantSpec:
    """``[plant] kind = "mujoco"``: a MuJoCo model and the values that override its own.

    Every ``None`` keeps the model file's value. A plant stepped from Python (``stepped``): the
    engine builds it with :meth:`build` and drives it with :func:`etsmc.engine.run_stepped`.
    """

    kind: Literal["mujoco"] = "mujoco"
    model: str | None = None
    """Path of an MJCF file; ``None``: the shipped ``diffdrive.xml``."""
    friction: Positive | None = None
    """Sliding friction coefficient of every geom that has friction (floor and wheels; the
    shipped file: 1.5). MuJoCo uses the larger of two touching geoms' coefficients."""
    timestep: Annotated[float, Field(gt=0.0, le=0.01)] | None = None
    """s, MuJoCo's timestep ``h`` (shipped file: 0.001)."""
    kv: Positive | None = None
    """N m s/rad, gain of both wheel velocity actuators, torque ``kv (omega_set - omega)``
    (shipped file: 1.0)."""
    wheel_speed_limit: Positive | None = None
    """rad/s, the set-points' range ``[-limit, limit]`` (shipped file: 150)."""

    @model_validator(mode="after")
    def _resolve(self, info: ValidationInfo):
        """A relative ``model`` is found beside the scenario file (the validation context's
        ``base_dir``), as a recorded reference path is."""
        base = (info.context or {}).get("base_dir") if info is not None else None
        if self.model is not None and base and not Path(self.model).expanduser().is_absolute():
            object.__setattr__(self, "model", str((Path(base) / self.model).absolute()))
        return self
    torque_limit: Positive | None = None
    """N m, each wheel motor's torque range ``[-limit, limit]`` (shipped file: 0.5)."""

    name: ClassVar[str] = "mujoco"
    role: ClassVar[str] = "plant"
    torques: ClassVar[bool] = True
    """Whether it models wheel torques (a free-spinning wheel fault needs that)."""
    stepped: ClassVar[bool] = True
    """Stepped from Python, not by the compiled loop (MuJoCo's physics)."""
    state_size: ClassVar[int] = 3
    """What the loop reads of it: the pose."""

    def pack(self, ctx: Context) -> np.ndarray:
        """No packed parameters: the model is the plant."""
        return np.zeros(0)

    def initial_state(self, ctx: Context) -> np.ndarray:
        """The pose (the model holds the rest of its state)."""
        return np.array(ctx.q0, dtype=np.float64)

    def build(self, scenario) -> MujocoPlant:
        """The plant of ``scenario`` (its model loaded, checked against the actuator's
        geometry): :class:`PlantError` in one line when it cannot be."""
        from etsmc.simulate import check_geometry

        plant = MujocoPlant.from_spec(self, scenario.simulation.dt)
        check_geometry(scenario, plant)
        return plant


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise PlantError(EXTRA_MESSAGE) from None
    return mujoco


def model_path(spec: MujocoPlantSpec) -> Path:
    """The MJCF file of ``spec``: its ``model``, or the shipped file."""
    if spec.model is not None:
        return Path(spec.model)
    return Path(str(resources.files("etsmc.plants") / MODEL_FILE))


def _one_line(text: str) -> str:
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def load_model(path: Path):
    """``mujoco.MjModel`` of the MJCF file ``path``, checked for what the plant needs.

    Raises :class:`PlantError` (one line naming the file) when mujoco is missing, the file
    cannot be read, MuJoCo refuses it, or it lacks a body ``chassis`` with a free joint, or for
    each of ``wheel_left`` / ``wheel_right`` a child body of the chassis with a hinge joint of the
    same name, a cylinder or sphere geom (its radius is the wheel radius) and a velocity actuator
    of the same name on that joint. The two wheel radii must be equal.
    """
    mujoco = _mujoco()
    if not path.is_file():
        raise PlantError(f"{path}: MJCF file not found" if not path.exists()
                         else f"{path}: not a file")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # MuJoCo reports every refusal as a ValueError
        raise PlantError(f"{path}: MuJoCo refused the model: {_one_line(exc)}") from None
    _check_names(mujoco, model, path)
    return model


def _check_names(mujoco, model, path: Path) -> None:
    obj = mujoco.mjtObj
    chassis = mujoco.mj_name2id(model, obj.mjOBJ_BODY, CHASSIS)
    if chassis < 0:
        raise PlantError(f"{path}: no body named {CHASSIS!r}")
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    if model.body_jntnum[chassis] < 1 or model.jnt_type[model.body_jntadr[chassis]] != free:
        raise PlantError(f"{path}: body {CHASSIS!r} has no free joint as its first joint")
    radii = []
    for name in WHEELS:
        body = mujoco.mj_name2id(model, obj.mjOBJ_BODY, name)
        joint = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, name)
        act = mujoco.mj_name2id(model, obj.mjOBJ_ACTUATOR, name)
        if body < 0 or model.body_parentid[body] != chassis:
            raise PlantError(f"{path}: no body {name!r} that is a child of {CHASSIS!r}")
        if joint < 0 or model.jnt_type[joint] != int(mujoco.mjtJoint.mjJNT_HINGE) \
                or model.jnt_bodyid[joint] != body:
            raise PlantError(f"{path}: no hinge joint {name!r} in body {name!r}")
        if act < 0 or model.actuator_trnid[act, 0] != joint \
                or model.actuator_biastype[act] != int(mujoco.mjtBias.mjBIAS_AFFINE) \
                or model.actuator_biasprm[act, 2] != -model.actuator_gainprm[act, 0]:
            raise PlantError(f"{path}: no velocity actuator {name!r} on joint {name!r}")
        geoms = [g for g in range(model.body_geomadr[body],
                                  model.body_geomadr[body] + model.body_geomnum[body])
                 if model.geom_type[g] in _wheel_types(mujoco)]
        if not geoms:
            raise PlantError(f"{path}: body {name!r} has no cylinder or sphere geom (the wheel)")
        radii.append(float(model.geom_size[geoms[0], 0]))
    if not math.isclose(radii[0], radii[1], rel_tol=1e-9):
        raise PlantError(f"{path}: the wheel radii differ ({radii[0]:g} m, {radii[1]:g} m)")


@plain_dataclass(frozen=True)
class PlantState:
    """A snapshot of the plant: MuJoCo's integration state and the unwrapped heading."""

    physics: np.ndarray
    theta: float


class MujocoPlant:
    """The MuJoCo plant; build it with :meth:`from_spec` (interface in the module docstring)."""

    def __init__(self, model, path: Path, dt_control: float):
        mujoco = _mujoco()
        self._mj = mujoco
        self.model = model
        self.data = mujoco.MjData(model)
        self.path = path
        obj = mujoco.mjtObj
        chassis = mujoco.mj_name2id(model, obj.mjOBJ_BODY, CHASSIS)
        jnt = model.body_jntadr[chassis]
        self._qadr = int(model.jnt_qposadr[jnt])
        self._vadr = int(model.jnt_dofadr[jnt])
        self._act = [mujoco.mj_name2id(model, obj.mjOBJ_ACTUATOR, n) for n in WHEELS]
        joints = [mujoco.mj_name2id(model, obj.mjOBJ_JOINT, n) for n in WHEELS]
        self._wheel_q = [int(model.jnt_qposadr[j]) for j in joints]
        self._wheel_v = [int(model.jnt_dofadr[j]) for j in joints]
        bodies = [mujoco.mj_name2id(model, obj.mjOBJ_BODY, n) for n in WHEELS]
        geom = next(g for g in range(model.body_geomadr[bodies[0]],
                                     model.body_geomadr[bodies[0]] + model.body_geomnum[bodies[0]])
                    if model.geom_type[g] in _wheel_types(mujoco))
        self.wheel_radius = float(model.geom_size[geom, 0])
        """m, the wheel radius ``r`` read from the model."""
        self.track_width = float(np.linalg.norm(model.body_pos[bodies[0]]
                                                - model.body_pos[bodies[1]]))
        """m, the track width ``L``: the distance between the wheel bodies' origins."""
        if self.track_width <= 0.0:
            raise PlantError(f"{path}: the two wheels are at the same place (track width 0)")
        self.saturated_steps = 0
        """Control periods in which a set-point was clipped to the wheel-speed limit."""
        self.requested_timestep = float(model.opt.timestep)
        self._dt = -1.0
        self._configure(dt_control)
        self._settled = self._settle()
        self._theta = 0.0
        self.reset((0.0, 0.0, 0.0))

    @classmethod
    def from_spec(cls, spec: MujocoPlantSpec, dt_control: float) -> MujocoPlant:
        """Load the model of ``spec``, apply its overrides, settle the robot on the floor.

        ``dt_control`` (s) is the controller's period (the scenario's ``dt``). Raises
        :class:`PlantError` as :func:`load_model` does.
        """
        path = model_path(spec)
        model = load_model(path)
        if spec.timestep is not None:
            model.opt.timestep = spec.timestep
        if spec.friction is not None:  # geoms with condim 1 (the casters) stay frictionless
            rubbing = model.geom_condim > 1
            model.geom_friction[rubbing, 0] = spec.friction
        plant_acts = [cls._actuator(model, n) for n in WHEELS]
        for a in plant_acts:
            if spec.kv is not None:
                model.actuator_gainprm[a, 0] = spec.kv
                model.actuator_biasprm[a, 2] = -spec.kv
            if spec.wheel_speed_limit is not None:
                model.actuator_ctrllimited[a] = 1
                model.actuator_ctrlrange[a] = (-spec.wheel_speed_limit, spec.wheel_speed_limit)
            if spec.torque_limit is not None:
                model.actuator_forcelimited[a] = 1
                model.actuator_forcerange[a] = (-spec.torque_limit, spec.torque_limit)
        return cls(model, path, dt_control)

    @staticmethod
    def _actuator(model, name: str) -> int:
        mujoco = _mujoco()
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    def _configure(self, dt_control: float) -> None:
        if not (dt_control > 0.0 and math.isfinite(dt_control)):
            raise PlantError(f"{self.path}: control period must be positive, got {dt_control!r}")
        n = max(1, math.ceil(dt_control / self.requested_timestep - 1e-9))
        self.substeps = n
        """MuJoCo steps per control period."""
        self.model.opt.timestep = dt_control / n
        self._dt = dt_control

    @property
    def timestep(self) -> float:
        """s, the MuJoCo timestep in use (``dt_control / substeps``)."""
        return float(self.model.opt.timestep)

    @property
    def kv(self) -> float:
        """N m s/rad, the wheel actuators' gain."""
        return float(self.model.actuator_gainprm[self._act[0], 0])

    def _settle(self) -> np.ndarray:
        """Let the robot come to rest on the floor from the model's reference pose; the settled
        ``qpos`` (height, pitch and roll of the chassis, wheel angles)."""
        mujoco, m, d = self._mj, self.model, self.data
        mujoco.mj_resetData(m, d)
        mujoco.mj_step(m, d, max(1, round(SETTLE_TIME / m.opt.timestep)))
        return d.qpos.copy()

    def reset(self, q0, velocity=None) -> None:
        """Put the robot at the pose ``q0 = (x, y, theta)`` (m, m, rad), at the settled height,
        pitch and roll: at rest with zero set-points, or, with ``velocity = (v, omega)`` (m/s,
        rad/s), already moving with it, its wheels rolling and their set-points on it."""
        mujoco, m, d = self._mj, self.model, self.data
        mujoco.mj_resetData(m, d)
        a = self._qadr
        d.qpos[:] = self._settled
        x, y, theta = (float(v) for v in q0)
        d.qpos[a] = x
        d.qpos[a + 1] = y
        settled_quat = self._settled[a + 3:a + 7].copy()
        d.qpos[a + 3:a + 7] = _with_yaw(mujoco, settled_quat, theta - _yaw(settled_quat))
        d.qvel[:] = 0.0
        d.ctrl[:] = 0.0
        if velocity is not None:
            v, omega = (float(u) for u in velocity)
            b = self._vadr
            d.qvel[b] = v * math.cos(theta)
            d.qvel[b + 1] = v * math.sin(theta)
            d.qvel[b + 5] = omega  # body frame; the settled chassis is level to 0.01 degrees
            sp = self.wheel_setpoints((v, omega), (0.0, 0.0))
            for i in range(2):
                d.qvel[self._wheel_v[i]] = sp[i]
                d.ctrl[self._act[i]] = sp[i]
        mujoco.mj_forward(m, d)
        self._theta = theta
        self.saturated_steps = 0

    def pose(self) -> tuple[float, float, float]:
        """``(x, y, theta)`` of the chassis frame (the axle midpoint); ``theta`` the heading of its
        forward axis projected on the floor, unwrapped across steps."""
        a = self._qadr
        q = self.data.qpos
        return float(q[a]), float(q[a + 1]), self._theta

    def wheel_setpoints(self, V, d) -> tuple[float, float]:
        """rad/s, ``(omega_L, omega_R)`` for command ``V`` and disturbance ``d`` (module
        docstring), before the wheel-speed limit."""
        v = V[0] + d[0]
        w = (V[1] + d[1]) * self.track_width / 2.0
        return (v - w) / self.wheel_radius, (v + w) / self.wheel_radius

    def step(self, V, d, dt_control: float) -> None:
        """Hold the set-points of ``V + d`` for one control period ``dt_control`` (s)."""
        if dt_control != self._dt:
            self._configure(dt_control)
        m, data = self.model, self.data
        sp = self.wheel_setpoints(V, d)
        for i, a in enumerate(self._act):
            if m.actuator_ctrllimited[a]:
                lo, hi = m.actuator_ctrlrange[a]
                if not lo <= sp[i] <= hi:
                    self.saturated_steps += 1
                    break
        data.ctrl[self._act[0]] = sp[0]
        data.ctrl[self._act[1]] = sp[1]
        self._mj.mj_step(m, data, self.substeps)
        yaw = _yaw(data.qpos[self._qadr + 3:self._qadr + 7])
        # unwrapping per control period assumes |omega| dt_control < pi
        self._theta += math.remainder(yaw - self._theta, 2.0 * math.pi)

    def body_velocity(self) -> tuple[float, float, float]:
        """``(v_forward, v_lateral, omega)`` of the chassis (m/s, m/s, rad/s): its velocity along
        and across its heading, and its yaw rate."""
        v = self.data.qvel
        b = self._vadr
        c, s = math.cos(self._theta), math.sin(self._theta)
        # free joint: linear velocity in the world frame, angular velocity in the body frame
        rot = np.empty(9)
        self._mj.mju_quat2Mat(rot, self.data.qpos[self._qadr + 3:self._qadr + 7])
        w_world = rot.reshape(3, 3) @ v[b + 3:b + 6]
        return (float(c * v[b] + s * v[b + 1]), float(-s * v[b] + c * v[b + 1]), float(w_world[2]))

    def odometry_velocity(self) -> tuple[float, float]:
        """``(v, omega)`` the wheels' speeds imply if they rolled without slipping (m/s, rad/s)."""
        wl, wr = (float(self.data.qvel[i]) for i in self._wheel_v)
        r, L = self.wheel_radius, self.track_width
        return r * (wr + wl) / 2.0, r * (wr - wl) / L

    def state(self) -> PlantState:
        """A snapshot for :meth:`restore` (MuJoCo's full integration state)."""
        mujoco = self._mj
        sig = mujoco.mjtState.mjSTATE_INTEGRATION
        buf = np.empty(mujoco.mj_stateSize(self.model, sig))
        mujoco.mj_getState(self.model, self.data, buf, sig)
        return PlantState(physics=buf, theta=self._theta)

    def restore(self, s: PlantState) -> None:
        """Return to the snapshot ``s`` of :meth:`state`."""
        mujoco = self._mj
        mujoco.mj_setState(self.model, self.data, s.physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.model, self.data)
        self._theta = s.theta


def _wheel_types(mujoco) -> tuple[int, int]:
    return int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_SPHERE)


def _yaw(quat) -> float:
    """Heading of the body's x axis projected on the floor, from the quaternion ``(w, x, y, z)``."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _with_yaw(mujoco, quat: np.ndarray, dyaw: float) -> np.ndarray:
    """``quat`` turned by ``dyaw`` about the world's vertical axis."""
    turn = np.array([math.cos(dyaw / 2.0), 0.0, 0.0, math.sin(dyaw / 2.0)])
    out = np.empty(4)
    mujoco.mju_mulQuat(out, turn, quat)
    return out
