"""The motor drivers: joint PD plus feed-forward torque, at the plant's rate, torque limited."""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.timing import timed
from quad_drake.control import motor_command
from quad_drake.robot.model import Robot


@dataclasses.dataclass
class MotorDriverConfig:
    """torque_limit_fraction: fraction of each joint's URDF effort limit the drivers allow
    (1.0 = the datasheet limit)."""

    torque_limit_fraction: float = 1.0

    def validate(self):
        if not 0 < self.torque_limit_fraction <= 1.0:
            raise ValueError("actuators.torque_limit_fraction: must be in (0, 1]")


class MotorDrivers(LeafSystem):
    """The robot's motor drivers (the A1's run joint PD on board, at a higher rate than the
    controller).

    .. pydrake_system::

        name: motor_drivers
        input_ports:
        - motor_command
        - plant_state
        output_ports:
        - actuation

    tau = clip(kp (q_des - q) + kd (v_des - v) + tau_ff, -limit, limit) with q, v the
    joints' present state, evaluated every plant step (0 for a joint whose command is not
    finite); actuation is in the plant's actuator
    order. The saturation count is in the `saturated` output (per joint, 0/1).
    """

    def __init__(self, *, robot: Robot, index_maps, config: MotorDriverConfig, weakness=None):
        """weakness: each joint's torque-limit fraction (12, project order) on top of
        config's (a weak motor), or None."""
        super().__init__()
        self.set_name("motor_drivers")
        self._index_maps = index_maps
        self._order = index_maps.actuator_from_project
        self._limits = robot.torque_limits * config.torque_limit_fraction
        if weakness is not None:
            self._limits = self._limits * np.asarray(weakness, dtype=float)
        self.motor_command_input = self.DeclareVectorInputPort(
            "motor_command", motor_command.MOTOR_COMMAND_SIZE
        )
        self.plant_state_input = self.DeclareVectorInputPort(
            "plant_state", index_maps.nq + index_maps.nv
        )
        self.actuation_output = self.DeclareVectorOutputPort(
            "actuation", 12, timed("motor_drivers")(self._calc_actuation)
        )

    def joint_torques(self, context) -> np.ndarray:
        """The drivers' torques in project order (before reordering for the plant)."""
        q_desired, v_desired, kp, kd, tau = motor_command.unpack(
            self.motor_command_input.Eval(context)
        )
        x = self.plant_state_input.Eval(context)
        q = self._index_maps.joint_positions(x[: self._index_maps.nq])
        v = self._index_maps.joint_velocities(x[self._index_maps.nq :])
        torque = kp * (q_desired - q) + kd * (v_desired - v) + tau
        # A non-finite command (a controller fault) must never reach the motor: that
        # joint goes limp (zero torque) rather than NaN.
        torque = np.where(np.isfinite(torque), torque, 0.0)
        return np.minimum(np.maximum(torque, -self._limits), self._limits)

    def _calc_actuation(self, context, output: BasicVector):
        output.SetFromVector(self.joint_torques(context)[self._order])
