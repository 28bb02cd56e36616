"""Operator commands: what the paper's joystick sends (section 3.1): vx, vy, wz.

Velocities are in the yaw-aligned body frame (vx forward, vy left) and wz is the yaw rate.
Chosen in the scenario YAML by tag: !Stand, !ConstantVelocity, !VelocitySchedule, !Teleop.
"""

import dataclasses
import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


@dataclasses.dataclass
class Stand:
    """No motion: the robot stands (or steps in place with a gait)."""

    def validate(self):
        pass

    def velocity_at(self, time: float) -> np.ndarray:
        return np.zeros(3)


MAX_VELOCITY = (3.0, 2.0, 4.0)
"""|vx| [m/s], |vy| [m/s], |wz| [rad/s]: beyond these no small quadruped goes."""


def check_velocity(key: str, vx: float, vy: float, wz: float):
    """ValueError naming key when a commanded (vx, vy, wz) is beyond MAX_VELOCITY."""
    if any(abs(value) > limit for value, limit in zip((vx, vy, wz), MAX_VELOCITY)):
        raise ValueError(
            f"{key}: vx, vy, wz = {vx:g}, {vy:g}, {wz:g} beyond what a small quadruped can do "
            "(|vx| <= 3 m/s, |vy| <= 2 m/s, |wz| <= 4 rad/s)"
        )


@dataclasses.dataclass
class ConstantVelocity:
    """vx, vy [m/s], wz [rad/s], commanded from start_time [s] on."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0
    start_time: float = 1.0

    def validate(self):
        if self.start_time < 0:
            raise ValueError("command.start_time: must be >= 0")
        check_velocity("command", self.vx, self.vy, self.wz)

    def velocity_at(self, time: float) -> np.ndarray:
        if time < self.start_time:
            return np.zeros(3)
        return np.array([self.vx, self.vy, self.wz])


@dataclasses.dataclass
class VelocitySchedule:
    """points: [t, vx, vy, wz] rows; each holds from its t until the next (stop and go).
    Before the first t the command is zero."""

    points: list[list[float]] = dataclasses.field(default_factory=list)

    def validate(self):
        if not self.points:
            raise ValueError("command.points: needs at least one [t, vx, vy, wz] row")
        for row in self.points:
            if len(row) != 4:
                raise ValueError(f"command.points: each row is [t, vx, vy, wz], got {row}")
        times = [row[0] for row in self.points]
        if any(b < a for a, b in zip(times, times[1:])):
            raise ValueError("command.points: times must not decrease")
        if times[0] < 0:
            raise ValueError(f"command.points: times must be >= 0, got {times[0]}")
        for index, (_, vx, vy, wz) in enumerate(self.points):
            check_velocity(f"command.points[{index}]", vx, vy, wz)

    def velocity_at(self, time: float) -> np.ndarray:
        current = np.zeros(3)
        for row in self.points:
            if row[0] <= time:
                current = np.asarray(row[1:4], dtype=float)
        return current


@dataclasses.dataclass
class Teleop:
    """Driven live from the browser (apps/teleop.py): Meshcat gamepad, or W/S, A/D, Q/E
    keys (space stops). max_vx, max_vy [m/s], max_wz [rad/s] scale full stick/key."""

    max_vx: float = 0.6
    max_vy: float = 0.3
    max_wz: float = 1.0

    def validate(self):
        if min(self.max_vx, self.max_vy, self.max_wz) <= 0:
            raise ValueError("command: max_vx, max_vy, max_wz must be > 0")

    def velocity_at(self, time: float) -> np.ndarray:
        return np.zeros(3)  # the live source overrides this


# (typing.Union: Drake's yaml_load_typed reads the variant's !Tag from it.)
CommandVariant = typing.Union[Stand, ConstantVelocity, VelocitySchedule, Teleop]  # noqa: UP007


class ScriptedCommandSource(LeafSystem):
    """The scripted operator: a scenario's command as a function of time.

    .. pydrake_system::

        name: command_source
        output_ports:
        - command

    command: [vx, vy, wz] (yaw-aligned body frame).
    """

    def __init__(self, *, command):
        super().__init__()
        self.set_name("command_source")
        self._command = command
        self.command_output = self.DeclareVectorOutputPort("command", 3, self._calc_command)

    def _calc_command(self, context, output: BasicVector):
        output.SetFromVector(self._command.velocity_at(context.get_time()))
