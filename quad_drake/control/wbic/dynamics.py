"""The robot's rigid-body terms from Pinocchio for one estimated state.

Pinocchio's free flyer is used as is: q = [p_WB, quaternion xyzw, joints], v = [v_WB in B,
w_WB in B, joint rates] (joints mapped by name). Feet: the four foot frames' centres, their
translational Jacobians J_F (LOCAL_WORLD_ALIGNED) and J_F-dot v (classical acceleration at
zero qddot).
"""

import dataclasses
import math

import numpy as np
import pinocchio

from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.robot.model import Robot

_LOCAL_WORLD_ALIGNED = pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclasses.dataclass
class FloatingBaseState:
    """One estimated state in Pinocchio's coordinates, and the world-frame base terms.

    q (19), v (18): Pinocchio's; R_WB (3x3), p_WB, w_W (w_WB in W), v_W (v_WB in W): the
    base origin's."""

    q: np.ndarray
    v: np.ndarray
    R_WB: np.ndarray
    p_WB: np.ndarray
    w_W: np.ndarray
    v_W: np.ndarray


@dataclasses.dataclass
class DynamicsTerms:
    """M, M^-1 (18x18), h = C v + g (18), J_feet (12x18), J_feet-dot v (12), p_WF (4x3)."""

    M: np.ndarray
    Minv: np.ndarray
    h: np.ndarray
    J_feet: np.ndarray
    J_feet_dot_v: np.ndarray
    p_WF: np.ndarray


class RobotDynamics:
    """Pinocchio's model of the robot (read from the URDF) and its scratch data (not state:
    every call recomputes from its arguments)."""

    def __init__(self, robot: Robot):
        model = robot.pinocchio_model
        self.model = model
        self._data = model.createData()
        self.q_joints = robot.pinocchio_q_joints
        self.v_joints = robot.pinocchio_v_joints
        self._foot_frames = [model.getFrameId(name) for name in robot.foot_frame_names]
        if model.nv != 18 or sorted(self.v_joints.tolist()) != list(range(6, 18)):
            raise ValueError(f"{robot.name}: expected a free-flyer model with 12 joints")
        self.nv = model.nv
        q_nominal = robot.pinocchio_q(robot.nominal_joint_positions)
        M = pinocchio.crba(model, self._data, q_nominal)
        Minv = pinocchio.computeMinverse(model, self._data, q_nominal)
        # Pinocchio versions that fill only the upper triangles.
        self._symmetrize = not (np.allclose(M, M.T) and np.allclose(Minv, Minv.T))
        self._zero_v = np.zeros(model.nv)

    def state(self, base, joint_positions, joint_velocities) -> FloatingBaseState:
        """The estimator's base state [quaternion wxyz of R_WB, p_WB, w_WB in W, v_WB in W]
        (13) and the joints (12 each, project order) in Pinocchio's coordinates. Raises
        ValueError on a zero quaternion."""
        norm = math.sqrt(float(base[0:4] @ base[0:4]))
        if not norm > 1e-9:
            raise ValueError("zero quaternion")
        qw, qx, qy, qz = (base[0:4] / norm).tolist()
        R_WB = rotation_from_quaternion(base[0:4])
        p_WB, w_W, v_W = base[4:7], base[7:10], base[10:13]
        q = np.empty(self.model.nq)
        q[0:3] = p_WB
        q[3:7] = (qx, qy, qz, qw)
        q[self.q_joints] = joint_positions
        v = np.empty(self.nv)
        v[0:3] = v_W @ R_WB  # R_WB^T v_W
        v[3:6] = w_W @ R_WB
        v[self.v_joints] = joint_velocities
        return FloatingBaseState(q=q, v=v, R_WB=R_WB, p_WB=p_WB, w_W=w_W, v_W=v_W)

    def terms(self, q, v) -> DynamicsTerms:
        """M, M^-1, h, the feet's Jacobians, J-dot v and positions (one Pinocchio pass
        each)."""
        model, data = self.model, self._data
        M = pinocchio.crba(model, data, q).copy()
        Minv = pinocchio.computeMinverse(model, data, q).copy()
        if self._symmetrize:
            M = np.triu(M) + np.triu(M, 1).T
            Minv = np.triu(Minv) + np.triu(Minv, 1).T
        h = pinocchio.nonLinearEffects(model, data, q, v).copy()
        J_feet, J_feet_dot_v, p_WF = self._feet(q, v)
        return DynamicsTerms(
            M=M, Minv=Minv, h=h, J_feet=J_feet, J_feet_dot_v=J_feet_dot_v, p_WF=p_WF
        )

    def _feet(self, q, v):
        model, data = self.model, self._data
        pinocchio.forwardKinematics(model, data, q, v, self._zero_v)
        pinocchio.computeJointJacobians(model, data)
        pinocchio.updateFramePlacements(model, data)
        J_feet = np.empty((12, self.nv))
        J_feet_dot_v = np.empty(12)
        p_WF = np.empty((4, 3))
        for leg, frame in enumerate(self._foot_frames):
            J_feet[3 * leg : 3 * leg + 3] = pinocchio.getFrameJacobian(
                model, data, frame, _LOCAL_WORLD_ALIGNED
            )[0:3]
            J_feet_dot_v[3 * leg : 3 * leg + 3] = pinocchio.getFrameClassicalAcceleration(
                model, data, frame, _LOCAL_WORLD_ALIGNED
            ).linear
            p_WF[leg] = data.oMf[frame].translation
        return J_feet, J_feet_dot_v, p_WF
