"""What a scenario does to the robot from outside (F9): pushes and payloads.

`disturbances:` in a scenario is a list of tagged entries, several of which may be combined:

    disturbances:
      - !Push {start_time: 3.0, duration: 0.1, force: [0.0, 80.0, 0.0], body: trunk}
      - !Payload {mass: 3.0, offset: [0.05, 0.0, 0.04]}
      - !SensorDropout {sensor: foot_force, legs: [FR], start_time: 4.0, duration: 0.2}
      - !SensorBias {sensor: gyroscope, bias: [0.0, 0.0, 0.02]}
      - !MotorWeakness {joints: [FR_calf], torque_fraction: 0.5}
      - !SolverFailure {component: mpc, start_time: 4.0, duration: 0.3}

A push is a force [N] in the world frame on a body of the robot (by its URDF link name;
empty: the trunk, Robot.trunk_body_name), at that body's origin,
from start_time [s] for duration [s] (its impulse is force x duration [N s]). It enters the
plant through Drake's ExternallyAppliedSpatialForce input (`PushSource`). A payload is a
body of that mass [kg] welded to the trunk at offset [m] (in the trunk's frame), a solid
cube of PAYLOAD_SIDE, with the matching inertia; the controller is not told about it. A
foot-sensor dropout makes the listed legs' sensors read no force (no contact) over its
window; an IMU dropout holds the IMU's last readings over its window. A sensor bias is a constant offset on the gyroscope's rates [rad/s] (which the
IMU's attitude estimate integrates in yaw, sensors/imu.py) or the accelerometer's specific
force [m/s^2]. A weak motor's driver gives at most torque_fraction of its torque limit. A
solver failure makes the MPC's QP (component mpc) or the WBIC's (wbic) report failure over
its window, so that the component takes its failure path as a real failure would
(control/safe_stand.py hands over to a safe stand when that lasts too long).
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.framework import LeafSystem

from quad_drake.robot.model import JOINT_KINDS, LEG_NAMES

PAYLOAD_SIDE = 0.1
"""[m] A payload's cube side (its inertia is the solid cube's)."""


def _vector3(value, key: str):
    if len(value) != 3:
        raise ValueError(f"{key}: needs 3 numbers [x, y, z], got {len(value)}")
    if not all(math.isfinite(v) for v in value):
        raise ValueError(f"{key}: must be finite, got {value}")


def _window(start_time: float, duration: float, key: str):
    if not start_time >= 0:
        raise ValueError(f"{key}.start_time: must be >= 0 s, got {start_time}")
    if not duration > 0:
        raise ValueError(f"{key}.duration: must be > 0 s, got {duration}")


@dataclasses.dataclass
class Push:
    """A force [N] in the world frame on `body` (a URDF link of the robot; empty: its
    trunk) from start_time [s] for duration [s]."""

    start_time: float = 3.0
    duration: float = 0.1
    force: list[float] = dataclasses.field(default_factory=lambda: [0.0, 80.0, 0.0])
    body: str = ""

    def validate(self, key: str):
        _window(self.start_time, self.duration, key)
        _vector3(self.force, f"{key}.force")
        if np.linalg.norm(self.force) > 2000.0:
            raise ValueError(f"{key}.force: at most 2000 N, got {np.linalg.norm(self.force):.0f}")

    @property
    def impulse(self) -> float:
        """|force| x duration [N s]."""
        return float(np.linalg.norm(self.force) * self.duration)


@dataclasses.dataclass
class Payload:
    """mass [kg] welded to the trunk at offset [m] (trunk frame)."""

    mass: float = 3.0
    offset: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.05])

    def validate(self, key: str):
        if not 0.0 < self.mass <= 20.0:
            raise ValueError(f"{key}.mass: must be in (0, 20] kg, got {self.mass}")
        _vector3(self.offset, f"{key}.offset")
        if np.linalg.norm(self.offset) > 0.5:
            raise ValueError(f"{key}.offset: at most 0.5 m from the trunk's origin")


DROPOUT_SENSORS = ("foot_force", "imu")
"""The sensors a !SensorDropout can silence."""


@dataclasses.dataclass
class SensorDropout:
    """The `sensor`'s readings lost from start_time [s] for duration [s]: foot_force, for
    `legs` (FR, FL, RR, RL), reads no force; imu holds its last readings (legs unused)."""

    sensor: str = "foot_force"
    legs: list[str] = dataclasses.field(default_factory=lambda: ["FR"])
    start_time: float = 4.0
    duration: float = 0.2

    def validate(self, key: str):
        if self.sensor not in DROPOUT_SENSORS:
            raise ValueError(
                f"{key}.sensor: {self.sensor!r} (a dropout of: {', '.join(DROPOUT_SENSORS)})"
            )
        unknown = [leg for leg in self.legs if leg not in LEG_NAMES]
        if self.sensor == "foot_force" and (unknown or not self.legs):
            raise ValueError(f"{key}.legs: from {', '.join(LEG_NAMES)}, got {self.legs}")
        _window(self.start_time, self.duration, key)


@dataclasses.dataclass
class MotorWeakness:
    """The motors of `joints` (FR_calf, ... : leg and joint kind) give at most
    torque_fraction of their torque limit."""

    joints: list[str] = dataclasses.field(default_factory=lambda: ["FR_calf"])
    torque_fraction: float = 0.5

    def validate(self, key: str):
        known = [f"{leg}_{kind}" for leg in LEG_NAMES for kind in JOINT_KINDS]
        unknown = [joint for joint in self.joints if joint not in known]
        if unknown or not self.joints:
            raise ValueError(f"{key}.joints: from {', '.join(known)}, got {self.joints}")
        if not 0.0 < self.torque_fraction <= 1.0:
            raise ValueError(
                f"{key}.torque_fraction: must be in (0, 1], got {self.torque_fraction}"
            )


BIAS_SENSORS = ("gyroscope", "accelerometer")
"""The sensors a !SensorBias can offset."""


@dataclasses.dataclass
class SensorBias:
    """A constant offset on the `sensor`'s readings: gyroscope [rad/s] or accelerometer
    [m/s^2], per axis of the IMU's frame."""

    sensor: str = "gyroscope"
    bias: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.02])

    def validate(self, key: str):
        if self.sensor not in BIAS_SENSORS:
            raise ValueError(
                f"{key}.sensor: {self.sensor!r} (a bias of: {', '.join(BIAS_SENSORS)})"
            )
        _vector3(self.bias, f"{key}.bias")


SOLVER_COMPONENTS = ("mpc", "wbic")
"""The components whose solver a !SolverFailure can fail."""


@dataclasses.dataclass
class SolverFailure:
    """The `component`'s solver (mpc or wbic) fails from start_time [s] for duration [s]."""

    component: str = "mpc"
    start_time: float = 4.0
    duration: float = 0.3

    def validate(self, key: str):
        if self.component not in SOLVER_COMPONENTS:
            raise ValueError(
                f"{key}.component: {self.component!r} (a solver of: {', '.join(SOLVER_COMPONENTS)})"
            )
        _window(self.start_time, self.duration, key)


# (typing.Union: Drake's yaml_load_typed reads the variant's !Tag from it.)
DisturbanceVariant = typing.Union[  # noqa: UP007
    Push, Payload, SensorDropout, SensorBias, MotorWeakness, SolverFailure
]


def foot_dropouts(disturbances: list) -> list[tuple[np.ndarray, float, float]]:
    """(legs silenced (4 bool, FR FL RR RL), start [s], end [s]) of each foot-force dropout."""
    return [
        (np.isin(LEG_NAMES, d.legs), d.start_time, d.start_time + d.duration)
        for d in disturbances
        if isinstance(d, SensorDropout) and d.sensor == "foot_force"
    ]


def imu_dropouts(disturbances: list) -> list[tuple[float, float]]:
    """(start [s], end [s]) of each IMU dropout."""
    return [
        (d.start_time, d.start_time + d.duration)
        for d in disturbances
        if isinstance(d, SensorDropout) and d.sensor == "imu"
    ]


def sensor_bias(disturbances: list, sensor: str) -> np.ndarray:
    """The summed !SensorBias offsets (3) of `sensor` (gyroscope or accelerometer)."""
    total = np.zeros(3)
    for d in disturbances:
        if isinstance(d, SensorBias) and d.sensor == sensor:
            total += np.asarray(d.bias, dtype=float)
    return total


def solver_failures(disturbances: list, component: str) -> list[tuple[float, float]]:
    """(start [s], end [s]) of each !SolverFailure of `component` (mpc or wbic)."""
    return [
        (d.start_time, d.start_time + d.duration)
        for d in disturbances
        if isinstance(d, SolverFailure) and d.component == component
    ]


def torque_fractions(disturbances: list) -> np.ndarray:
    """Each joint's torque-limit fraction (12, project order: leg-major, hip thigh calf)
    under the !MotorWeakness entries (the smallest where several name a joint)."""
    fractions = np.ones(len(LEG_NAMES) * len(JOINT_KINDS))
    names = [f"{leg}_{kind}" for leg in LEG_NAMES for kind in JOINT_KINDS]
    for d in disturbances:
        if isinstance(d, MotorWeakness):
            for joint in d.joints:
                index = names.index(joint)
                fractions[index] = min(fractions[index], d.torque_fraction)
    return fractions


def disturbance_record(disturbance) -> dict:
    """A disturbance as the report lists it: {kind, its keys}, a push also impulse_Ns."""
    record = {"kind": type(disturbance).__name__, **dataclasses.asdict(disturbance)}
    if isinstance(disturbance, Push):
        record["impulse_Ns"] = disturbance.impulse
    return record


def validate_disturbances(disturbances: list, robot_bodies: list[str]):
    """ValueError naming disturbances[i].<key> for the first impossible entry."""
    for index, disturbance in enumerate(disturbances):
        key = f"disturbances[{index}]"
        disturbance.validate(key)
        if (
            isinstance(disturbance, Push)
            and disturbance.body
            and disturbance.body not in robot_bodies
        ):
            raise ValueError(
                f"{key}.body: no body {disturbance.body!r} in the robot "
                f"(bodies: {', '.join(robot_bodies)})"
            )


def add_payloads(plant, model_instance, trunk_name: str, disturbances: list) -> list:
    """Welds each !Payload's body to the trunk (before Finalize); returns their bodies."""
    bodies = []
    trunk = plant.GetBodyByName(trunk_name, model_instance)
    for index, payload in enumerate(d for d in disturbances if isinstance(d, Payload)):
        inertia = SpatialInertia(
            mass=payload.mass, p_PScm_E=np.zeros(3), G_SP_E=UnitInertia.SolidCube(PAYLOAD_SIDE)
        )
        body = plant.AddRigidBody(f"payload_{index}", model_instance, inertia)
        plant.WeldFrames(
            trunk.body_frame(), body.body_frame(), RigidTransform(np.asarray(payload.offset))
        )
        bodies.append(body)
    return bodies


def push_force(pushes: list, time: float) -> list[tuple[int, np.ndarray]]:
    """(push index, force [N]) of the pushes acting at time [s]."""
    return [
        (index, np.asarray(push.force, dtype=float))
        for index, push in enumerate(pushes)
        if push.start_time <= time < push.start_time + push.duration
    ]


class PushSource(LeafSystem):
    """The scenario's pushes as the plant's externally applied spatial forces.

    .. pydrake_system::

        name: push_source
        output_ports:
        - applied_spatial_force

    applied_spatial_force: a list of ExternallyAppliedSpatialForce, one per push acting now
    (world-frame force at its body's origin, no torque).
    """

    def __init__(self, *, plant, model_instance, trunk_name: str, pushes: list):
        super().__init__()
        self.set_name("push_source")
        self._pushes = list(pushes)
        self._bodies = [
            plant.GetBodyByName(push.body or trunk_name, model_instance).index()
            for push in self._pushes
        ]
        self.applied_spatial_force_output = self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces,
            {self.time_ticket()},
        )

    def _calc_forces(self, context, output):
        forces = []
        for index, force in push_force(self._pushes, context.get_time()):
            applied = ExternallyAppliedSpatialForce()
            applied.body_index = self._bodies[index]
            applied.p_BoBq_B = np.zeros(3)
            applied.F_Bq_W = SpatialForce(np.zeros(3), force)
            forces.append(applied)
        output.set_value(forces)
