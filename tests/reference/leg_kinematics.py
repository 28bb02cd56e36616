"""Analytic kinematics of the three-joint legs (hip roll, thigh pitch, calf pitch).

All arrays are per leg in the project order FR, FL, RR, RL; joint arrays are 12-vectors in
project order (see quad_drake.robot.model). Positions are of the foot centre (the sphere's
centre), expressed in the base frame B. The functions are vectorised over the four legs
because they run in 500 Hz callbacks. Tests check them against Pinocchio.
"""

import numpy as np


def _leg_constants(robot):
    legs = robot.legs
    p_BH = np.array([leg.p_BH for leg in legs])
    offset = np.array([leg.thigh_offset_y for leg in legs])
    l1 = np.array([leg.thigh_length for leg in legs])
    l2 = np.array([leg.calf_length for leg in legs])
    return p_BH, offset, l1, l2


def foot_positions_in_base(robot, joint_positions) -> np.ndarray:
    """p_BF for each leg (4x3) from the 12 joint angles."""
    q = np.asarray(joint_positions, dtype=float).reshape(4, 3)
    p_BH, offset, l1, l2 = _leg_constants(robot)
    q0, q1, q2 = q[:, 0], q[:, 1], q[:, 2]
    x = -l1 * np.sin(q1) - l2 * np.sin(q1 + q2)
    z_leg = -l1 * np.cos(q1) - l2 * np.cos(q1 + q2)
    y = offset * np.cos(q0) - z_leg * np.sin(q0)
    z = offset * np.sin(q0) + z_leg * np.cos(q0)
    return p_BH + np.stack([x, y, z], axis=1)


def leg_jacobians_in_base(robot, joint_positions) -> np.ndarray:
    """d p_BF / d q_leg for each leg, 4x3x3 (rows x, y, z; columns hip, thigh, calf)."""
    q = np.asarray(joint_positions, dtype=float).reshape(4, 3)
    _, offset, l1, l2 = _leg_constants(robot)
    q0, q1, q2 = q[:, 0], q[:, 1], q[:, 2]
    s0, c0 = np.sin(q0), np.cos(q0)
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    z_leg = -l1 * c1 - l2 * c12
    dx_dq1 = -l1 * c1 - l2 * c12
    dx_dq2 = -l2 * c12
    dzleg_dq1 = l1 * s1 + l2 * s12
    dzleg_dq2 = l2 * s12
    jacobians = np.zeros((4, 3, 3))
    jacobians[:, 0, 1] = dx_dq1
    jacobians[:, 0, 2] = dx_dq2
    jacobians[:, 1, 0] = -offset * s0 - z_leg * c0
    jacobians[:, 1, 1] = -dzleg_dq1 * s0
    jacobians[:, 1, 2] = -dzleg_dq2 * s0
    jacobians[:, 2, 0] = offset * c0 - z_leg * s0
    jacobians[:, 2, 1] = dzleg_dq1 * c0
    jacobians[:, 2, 2] = dzleg_dq2 * c0
    return jacobians


def inverse_kinematics(robot, p_BF) -> np.ndarray:
    """Joint angles (12, project order) that put each foot centre at p_BF (4x3).

    Knee-backward solution (calf angle negative), as on the Unitree robots, with the foot
    below the hip in the leg's plane (the locomotion workspace; a foot folded above the
    hip gets the mirrored hip angle, outside the joint limits). Targets out of reach are
    pulled onto the reachable workspace (the leg straightens towards them).
    """
    p_BF = np.asarray(p_BF, dtype=float).reshape(4, 3)
    p_BH, offset, l1, l2 = _leg_constants(robot)
    x, y, z = (p_BF - p_BH).T
    lateral_sq = np.maximum(y * y + z * z - offset * offset, 1e-12)
    leg_length = np.sqrt(lateral_sq)  # length of the leg in its sagittal plane, >0
    q0 = np.arctan2(z, y) - np.arctan2(-leg_length, offset)
    reach_sq = x * x + lateral_sq
    cos_knee = np.clip((reach_sq - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)
    q2 = -np.arccos(cos_knee)
    a = l1 + l2 * np.cos(q2)
    b = l2 * np.sin(q2)
    q1 = np.arctan2(-x, leg_length) - np.arctan2(b, a)
    q0 = (q0 + np.pi) % (2 * np.pi) - np.pi
    return np.stack([q0, q1, q2], axis=1).reshape(12)


def damped_inverse_apply(jacobians, vectors, damping: float = 1e-4) -> np.ndarray:
    """Joint rates (12) with J_i qdot_i = v_i per leg, damped near singularities (a straight
    knee): qdot = J^T (J J^T + damping I)^-1 v, so a singular leg never gives inf or NaN."""
    vectors = np.asarray(vectors, dtype=float).reshape(4, 3, 1)
    gram = jacobians @ np.transpose(jacobians, (0, 2, 1)) + damping * np.eye(3)
    return (np.transpose(jacobians, (0, 2, 1)) @ np.linalg.solve(gram, vectors)).reshape(12)
