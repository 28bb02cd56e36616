"""Name-based maps between Drake's and Pinocchio's coordinates and the project's order.

Drake (QuaternionFloatingJoint): q = [qw qx qy qz, x y z, joints in plant order],
v = [w_WB in W, v_WB in W, joint rates]. Pinocchio (free flyer): q = [x y z, qx qy qz qw,
joints in Pinocchio order], v = [v_WB in B, w_WB in B, joint rates]. Both floating bases sit
at the URDF root link's origin. Joint orders differ (Pinocchio sorts legs FL FR RL RR; Drake
keeps URDF order), so every map below is built from joint names, never assumed.
"""

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix

from quad_drake.robot.model import Robot


class IndexMaps:
    """Index arrays for one robot instance in one plant.

    drake_q_joints / drake_v_joints: indices into the plant's q / v of the 12 joints in
        project order (FR, FL, RR, RL; hip, thigh, calf).
    pinocchio_q_joints / pinocchio_v_joints: the same into Pinocchio's q / v.
    actuator_from_project: actuator-order vector = project-order vector[actuator_from_project]
        (the plant's actuation and desired-state ports use actuator order).
    """

    def __init__(self, *, robot: Robot, plant, model_instance):
        model = robot.pinocchio_model
        joints = [plant.GetJointByName(name, model_instance) for name in robot.joint_names]
        self.drake_q_joints = np.array([joint.position_start() for joint in joints])
        self.drake_v_joints = np.array([joint.velocity_start() for joint in joints])
        floating_body = plant.GetBodyByName(robot.floating_body_name, model_instance)
        self.drake_q_base = floating_body.floating_positions_start()
        self.drake_v_base = floating_body.floating_velocities_start_in_v()
        self.pinocchio_q_joints = robot.pinocchio_q_joints
        self.pinocchio_v_joints = robot.pinocchio_v_joints
        actuated_joint_names = [
            plant.get_joint_actuator(index).joint().name()
            for index in plant.GetJointActuatorIndices(model_instance)
        ]
        self.actuator_from_project = np.array(
            [robot.joint_names.index(name) for name in actuated_joint_names]
        )
        self.nq = plant.num_positions()
        self.nv = plant.num_velocities()
        self.pinocchio_nq = model.nq
        self.pinocchio_nv = model.nv

    # ----- Drake state pieces -----------------------------------------------------------

    def base_pose(self, q_drake):
        """(quaternion wxyz, p_WB) of the floating base from Drake's q."""
        start = self.drake_q_base
        return q_drake[start : start + 4], q_drake[start + 4 : start + 7]

    def joint_positions(self, q_drake):
        """Project-order joint positions of Drake's q (or of N rows of q, N x 12)."""
        return np.asarray(q_drake)[..., self.drake_q_joints]

    def joint_velocities(self, v_drake):
        return v_drake[self.drake_v_joints]

    # ----- Drake <-> Pinocchio ------------------------------------------------------------

    def drake_to_pinocchio(self, q_drake, v_drake):
        """(q, v) in Pinocchio's convention from Drake's."""
        quaternion_wxyz, p_WB = self.base_pose(q_drake)
        R_WB = RotationMatrix(Quaternion(quaternion_wxyz / np.linalg.norm(quaternion_wxyz)))
        R_BW = R_WB.inverse().matrix()
        start = self.drake_v_base
        w_WB_W = v_drake[start : start + 3]
        v_WB_W = v_drake[start + 3 : start + 6]
        q = np.zeros(self.pinocchio_nq)
        q[0:3] = p_WB
        q[3:6] = quaternion_wxyz[1:4]
        q[6] = quaternion_wxyz[0]
        q[self.pinocchio_q_joints] = q_drake[self.drake_q_joints]
        v = np.zeros(self.pinocchio_nv)
        v[0:3] = R_BW @ v_WB_W
        v[3:6] = R_BW @ w_WB_W
        v[self.pinocchio_v_joints] = v_drake[self.drake_v_joints]
        return q, v

    def pinocchio_to_drake(self, q_pinocchio, v_pinocchio):
        """(q, v) in Drake's convention from Pinocchio's (inverse of drake_to_pinocchio)."""
        quaternion_wxyz = np.array([q_pinocchio[6], *q_pinocchio[3:6]])
        R_WB = RotationMatrix(Quaternion(quaternion_wxyz / np.linalg.norm(quaternion_wxyz)))
        q = np.zeros(self.nq)
        v = np.zeros(self.nv)
        q[self.drake_q_base : self.drake_q_base + 4] = quaternion_wxyz
        q[self.drake_q_base + 4 : self.drake_q_base + 7] = q_pinocchio[0:3]
        q[self.drake_q_joints] = q_pinocchio[self.pinocchio_q_joints]
        start = self.drake_v_base
        v[start : start + 3] = R_WB.matrix() @ v_pinocchio[3:6]
        v[start + 3 : start + 6] = R_WB.matrix() @ v_pinocchio[0:3]
        v[self.drake_v_joints] = v_pinocchio[self.pinocchio_v_joints]
        return q, v

    def velocity_map(self, q_drake):
        """T with v_drake = T @ v_pinocchio at this configuration (nv x nv)."""
        quaternion_wxyz, _ = self.base_pose(q_drake)
        R_WB = RotationMatrix(
            Quaternion(quaternion_wxyz / np.linalg.norm(quaternion_wxyz))
        ).matrix()
        T = np.zeros((self.nv, self.pinocchio_nv))
        start = self.drake_v_base
        T[start : start + 3, 3:6] = R_WB
        T[start + 3 : start + 6, 0:3] = R_WB
        T[self.drake_v_joints, self.pinocchio_v_joints] = 1.0
        return T
