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
        if abs(self.vx) > 3 or abs(self.vy) > 2 or abs(self.wz) > 4:
            raise ValueError(
                "command: vx, vy, wz beyond what a small quadruped can do "
                "(|vx| <= 3 m/s, |vy| <= 2 m/s, |wz| <= 4 rad/s)"
            )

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
