"""Leg control without WBIC (the MIT baseline, F2): swing impedance and stance J^T f.

Swing legs follow the swing controller's references (control/swing_controller.py, the same
the WBIC follows): the motor command's joint targets are the leg inverse kinematics of the
reference (the motors' PD tracks it), and the feed-forward torque is a Cartesian impedance
tau = J^T R_BW (Kp (p_ref - p) + Kd (v_ref - v)).
Stance legs apply the MPC's ground reaction force: tau = -J^T R_BW f (J the foot Jacobian in
the base frame, f in world), with joint targets at the measured state so the motor PD adds
only damping. Every leg also gets the gravity torque of its own links, g_j(q) (Pinocchio):
the A1's legs are 56 % of its mass (the paper's 10 % assumption does not hold for it), and
the static joint torques are exactly tau = g_j(q) - J^T f.
"""

import dataclasses

import numpy as np
import pinocchio
from pydrake.systems.framework import LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.rotations import cross_rows, rotation_from_quaternion
from quad_drake.common.timing import timed
from quad_drake.control import motor_command
from quad_drake.robot.leg_kinematics import (
    damped_inverse_apply,
    foot_positions_in_base,
    inverse_kinematics,
    leg_jacobians_in_base,
)
from quad_drake.robot.model import Robot


@dataclasses.dataclass
class LegControllerParams:
    """Gains of MIT's leg control (YAML key controller.legs). kp_swing [N/m], kd_swing
    [N s/m]: Cartesian impedance in swing. kp_joint_swing [N m/rad], kd_joint_swing
    [N m s/rad]: the motors' joint PD in swing, around the reference's inverse kinematics.
    kd_joint_stance [N m s/rad]: joint damping in stance (no stiffness: the force comes from
    the MPC)."""

    kp_swing: float = parameter(500.0, minimum=0.0, unit="N/m")
    kd_swing: float = parameter(10.0, minimum=0.0, unit="N s/m")
    kp_joint_swing: float = parameter(20.0, minimum=0.0, unit="N m/rad")
    kd_joint_swing: float = parameter(0.8, minimum=0.0, unit="N m s/rad")
    kd_joint_stance: float = parameter(0.0, minimum=0.0, unit="N m s/rad")

    def validate(self, prefix: str = "controller.legs."):
        validate_fields(self, prefix)


class LegController(LeafSystem):
    """Swing impedance and stance force control of the four legs (see module docstring).

    .. pydrake_system::

        name: leg_controller
        input_ports:
        - base_state
        - joint_positions
        - joint_velocities
        - contact
        - foot_references
        - foot_forces
        output_ports:
        - motor_command

    foot_references (36): [p_ref, v_ref, a_ref] of the feet (world; the swing controller's).
    foot_forces: MPC ground reaction forces (12, world). A tick whose command would not be
    finite holds the previous one.
    """

    def __init__(
        self, *, robot: Robot, params: LegControllerParams, period: float = CONTROL_PERIOD
    ):
        super().__init__()
        params.validate()
        self.set_name("leg_controller")
        self._robot = robot
        self._params = params
        model = robot.pinocchio_model
        self._pinocchio_model = model
        self._pinocchio_data = model.createData()  # scratch space, not state
        self._pinocchio_q_joints = robot.pinocchio_q_joints
        self._pinocchio_v_joints = robot.pinocchio_v_joints
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", 12)
        self.joint_velocities_input = self.DeclareVectorInputPort("joint_velocities", 12)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        self.foot_references_input = self.DeclareVectorInputPort("foot_references", 36)
        self.foot_forces_input = self.DeclareVectorInputPort("foot_forces", 12)
        self._command = self.DeclareDiscreteState(motor_command.MOTOR_COMMAND_SIZE)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_update)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period, 0.0, timed("leg_controller")(self._calc_update)
        )
        self.motor_command_output = self.DeclareStateOutputPort("motor_command", self._command)

    def _calc_update(self, context, state):
        robot = self._robot
        base = self.base_state_input.Eval(context)
        R_WB = rotation_from_quaternion(base[0:4])
        p_WB, w_W, v_W = base[4:7], base[7:10], base[10:13]
        q = self.joint_positions_input.Eval(context)
        qdot = self.joint_velocities_input.Eval(context)
        contact = self.contact_input.Eval(context) > 0.5
        p_BF = foot_positions_in_base(robot, q)
        jacobians = leg_jacobians_in_base(robot, q)
        v_BF_rel = np.einsum("lij,lj->li", jacobians, qdot.reshape(4, 3))
        p_WF = p_WB + p_BF @ R_WB.T
        # Foot velocity in world: v_B + w x r + R (J qdot).
        v_WF = v_W + cross_rows(w_W, p_WF - p_WB) + v_BF_rel @ R_WB.T

        references = self.foot_references_input.Eval(context).reshape(3, 4, 3)
        p_ref, v_ref = references[0], references[1]
        forces_W = self.foot_forces_input.Eval(context).reshape(4, 3)
        swing_force_W = self._params.kp_swing * (p_ref - p_WF) + self._params.kd_swing * (
            v_ref - v_WF
        )
        force_B = np.where(contact[:, None], -forces_W, swing_force_W) @ R_WB
        tau = np.einsum("lji,lj->li", jacobians, force_B).reshape(12)
        tau += self._leg_gravity_torques(base[0:4], q)

        # Joint targets: swing legs the IK of the reference, stance legs where they are.
        p_ref_B = (p_ref - p_WB) @ R_WB
        v_ref_B = (v_ref - v_W - cross_rows(w_W, p_ref - p_WB)) @ R_WB
        q_swing = inverse_kinematics(robot, p_ref_B)
        jacobians_ref = leg_jacobians_in_base(robot, q_swing)
        qdot_swing = damped_inverse_apply(jacobians_ref, v_ref_B)
        stance_joints = np.repeat(contact, 3)
        q_desired = np.where(stance_joints, q, q_swing)
        v_desired = np.where(stance_joints, 0.0, qdot_swing)
        params = self._params
        kp = np.where(stance_joints, 0.0, params.kp_joint_swing)
        kd = np.where(stance_joints, params.kd_joint_stance, params.kd_joint_swing)
        command = motor_command.pack(q_desired, v_desired, kp, kd, tau)
        if np.all(np.isfinite(command)):  # (else the previous command is held)
            state.get_mutable_vector(self._command).SetFromVector(command)

    def _leg_gravity_torques(self, quaternion_wxyz, joint_positions) -> np.ndarray:
        """g_j(q): the joint rows of the generalized gravity at this attitude."""
        q = np.zeros(self._pinocchio_model.nq)
        q[3:6] = quaternion_wxyz[1:4]
        q[6] = quaternion_wxyz[0]
        q[self._pinocchio_q_joints] = joint_positions
        gravity = pinocchio.computeGeneralizedGravity(
            self._pinocchio_model, self._pinocchio_data, q
        )
        return gravity[self._pinocchio_v_joints]
