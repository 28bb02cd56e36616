"""Routes the motor command to the plant's PD-controlled actuators (actuator order)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.timing import timed
from quad_drake.control import motor_command


class MotorDrivers(LeafSystem):
    """The robot's motor drivers: joint PD and feed-forward torque, run by the plant.

    .. pydrake_system::

        name: motor_drivers
        input_ports:
        - motor_command
        output_ports:
        - desired_state
        - actuation

    desired_state ([q_des, v_des], 24) and actuation (tau_ff, 12) are in the plant's
    actuator order; the plant applies kp/kd from the scenario's `actuators` section and
    clamps to the URDF effort limits.
    """

    def __init__(self, *, index_maps):
        super().__init__()
        self.set_name("motor_drivers")
        self._order = index_maps.actuator_from_project
        self.motor_command_input = self.DeclareVectorInputPort(
            "motor_command", motor_command.MOTOR_COMMAND_SIZE)
        self.desired_state_output = self.DeclareVectorOutputPort(
            "desired_state", 24, timed("motor_drivers")(self._calc_desired_state))
        self.actuation_output = self.DeclareVectorOutputPort("actuation", 12, self._calc_actuation)

    def _calc_desired_state(self, context, output: BasicVector):
        q_desired, v_desired, _ = motor_command.unpack(self.motor_command_input.Eval(context))
        output.SetFromVector(np.concatenate([q_desired[self._order], v_desired[self._order]]))

    def _calc_actuation(self, context, output: BasicVector):
        _, _, tau = motor_command.unpack(self.motor_command_input.Eval(context))
        output.SetFromVector(tau[self._order])
