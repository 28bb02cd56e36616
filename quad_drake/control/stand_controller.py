"""Stand controller: rise from whatever crouch the robot starts in, then hold the stance.

The controller of F1, before the MPC exists. It uses only the joint encoders. At start it
latches the measured joint angles, computes where the feet are in the base frame B and
plans a straight, smooth (quintic) rise of the base to the nominal height above the mean
foot height, trunk level, feet where they are (so a foot on a step stays on the step). Each
tick it sends the joint targets of that plan (leg inverse kinematics) with a feed-forward
torque that carries the robot's weight:

    tau_ff,i = -J_i(q)^T [0, 0, f_i],   sum f_i = m g,  sum f_i (p_BF,i - p_BC)_xy = 0

(the least-norm vertical forces that hold the centre of mass C without moment; J_i is the
foot Jacobian in B, m the model's total mass).
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.timing import timed
from quad_drake.control import motor_command
from quad_drake.robot.leg_kinematics import (
    damped_inverse_apply,
    foot_positions_in_base,
    inverse_kinematics,
    leg_jacobians_in_base,
)
from quad_drake.robot.model import Robot

GRAVITY = 9.81


@dataclasses.dataclass
class StandControllerParams:
    """rise_duration [s]: time to go from the start crouch to the nominal stance.
    height_offset [m]: added to the model's nominal base height.
    kp [N m/rad], kd [N m s/rad]: the joint PD gains sent to the motors."""

    rise_duration: float = parameter(1.0, greater_than=0.0, unit="s")
    height_offset: float = parameter(0.0, unit="m")
    kp: float = parameter(60.0, minimum=0.0, unit="N m/rad")
    kd: float = parameter(2.0, minimum=0.0, unit="N m s/rad")

    def validate(self, prefix: str = "controller.stand."):
        validate_fields(self, prefix)


def _quintic(s):
    """Smooth 0->1 profile with zero velocity and acceleration at both ends; and d/ds."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


class StandController(LeafSystem):
    """Joint-space stand controller (see module docstring).

    .. pydrake_system::

        name: stand_controller
        input_ports:
        - joint_positions
        - joint_velocities
        output_ports:
        - motor_command

    motor_command is [q_des, v_des, kp, kd, tau_ff] (60, project order), updated at
    `period`.
    """

    def __init__(
        self, *, robot: Robot, params: StandControllerParams, period: float = CONTROL_PERIOD
    ):
        super().__init__()
        self._period = period
        self.set_name("stand_controller")
        self._robot = robot
        self._params = params
        self._target_height = robot.nominal_base_height - robot.foot_radius + params.height_offset
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", 12)
        self.joint_velocities_input = self.DeclareVectorInputPort("joint_velocities", 12)
        # State: the feet in B at start (12) and the command (36).
        self._start_feet = self.DeclareDiscreteState(12)
        self._command = self.DeclareDiscreteState(motor_command.MOTOR_COMMAND_SIZE)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            self._period, 0.0, timed("stand_controller")(self._calc_update)
        )
        self.motor_command_output = self.DeclareStateOutputPort("motor_command", self._command)

    def _calc_initialize(self, context, state):
        q = self.joint_positions_input.Eval(context)
        start = foot_positions_in_base(self._robot, q)
        state.get_mutable_vector(self._start_feet).SetFromVector(start.reshape(12))
        self._write_command(state, start, time=0.0)

    def _calc_update(self, context, state):
        start = context.get_discrete_state(self._start_feet).get_value().reshape(4, 3)
        self._write_command(state, start, time=context.get_time())

    def _write_command(self, state, start, time: float):
        # Target: same feet, base at the nominal height above their mean height.
        lift = self._target_height + start[:, 2].mean()
        target = start.copy()
        target[:, 2] -= lift
        state.get_mutable_vector(self._command).SetFromVector(
            stand_command(
                self._robot,
                start,
                target,
                time / self._params.rise_duration,
                self._params.rise_duration,
                kp=self._params.kp,
                kd=self._params.kd,
            )
        )


def stand_command(robot: Robot, start, target, s: float, duration: float, *, kp, kd):
    """The motor command (60) of a quintic move of the feet in B from start to target
    (4x3 [m]) over duration [s], at s = elapsed / duration (held at the target from s = 1):
    joint targets by inverse kinematics, joint PD gains kp, kd, and the feed-forward torque
    that carries the robot's weight at the present feet (module docstring)."""
    position, rate = _quintic(s)
    p_BF = start + position * (target - start)
    v_BF = (rate / duration) * (target - start) if s < 1.0 else np.zeros_like(start)
    q_desired = inverse_kinematics(robot, p_BF)
    jacobians = leg_jacobians_in_base(robot, q_desired)
    v_desired = damped_inverse_apply(jacobians, v_BF)
    # tau_leg = -J^T [0, 0, f]: minus f times the Jacobian's z row.
    tau = (-jacobians[:, 2, :] * weight_distribution(robot, p_BF)[:, None]).reshape(12)
    return motor_command.pack(q_desired, v_desired, kp, kd, tau)


def weight_distribution(robot: Robot, p_BF) -> np.ndarray:
    """The least-norm vertical foot forces [N] (4) that carry m g without moment about the
    nominal centre of mass, for feet at p_BF (4x3, B), clipped at zero."""
    p_BC = robot.p_BCom_nominal
    equations = np.vstack([np.ones(4), p_BF[:, 0] - p_BC[0], p_BF[:, 1] - p_BC[1]])
    rhs = np.array([robot.mass * GRAVITY, 0.0, 0.0])
    # Least-norm solution of the 3x4 system: A^T (A A^T)^-1 b.
    forces = equations.T @ np.linalg.solve(equations @ equations.T, rhs)
    return np.clip(forces, 0.0, None)
