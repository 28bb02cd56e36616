"""The WBIC's tasks (Kim et al. 2019; legged_control's Task, Cheetah's TaskSet): each a small
object with its Jacobian J (k x 18, Pinocchio's v), bias J-dot v (k), commanded acceleration
xddot = xddot_ref + Kp (x_ref - x) + Kd (xdot_ref - xdot) (k), and, for the kinematic
recursion, its position error and reference velocity (targets, k x 2).
"""

import dataclasses

import numpy as np
import pinocchio

from quad_drake.common.rotations import cross, rotation_from_roll_pitch_yaw, skew


@dataclasses.dataclass
class Task:
    """J (k x 18), J_dot_v (k), xddot (k) and targets (k x 2: [error, reference velocity])."""

    J: np.ndarray
    J_dot_v: np.ndarray
    xddot: np.ndarray
    targets: np.ndarray


def _targets(error, velocity) -> np.ndarray:
    targets = np.empty((len(error), 2))
    targets[:, 0] = error
    targets[:, 1] = velocity
    return targets


def body_orientation_task(*, R_WB, w_W, rpy_ref, w_ref, kp: float, kd: float, nv: int) -> Task:
    """The trunk's orientation: w_WB = R_WB w_B, so J = [0, R_WB, 0], J-dot v = 0;
    e_R = log(R_ref R_WB^T) in W, wdot = Kp e_R + Kd (w_ref - w)."""
    R_ref = rotation_from_roll_pitch_yaw(*rpy_ref.tolist())
    error = pinocchio.log3(R_ref @ R_WB.T)
    J = np.zeros((3, nv))
    J[:, 3:6] = R_WB
    return Task(J, np.zeros(3), kp * error + kd * (w_ref - w_W), _targets(error, w_ref))


def body_position_task(
    *, R_WB, p_WB, w_W, v_W, p_BC, p_ref, v_ref, kp: float, kd: float, nv: int
) -> Task:
    """The point C fixed in B at p_BC (the MPC's "COM"): p_WC = p_WB + R p_BC, so
    J = [R, -R [p_BC]x, 0] and J-dot v = w x v_WC."""
    r_W = R_WB @ p_BC
    p_WC = p_WB + r_W
    v_WC = v_W + cross(w_W, r_W)
    J = np.zeros((3, nv))
    J[:, 0:3] = R_WB
    J[:, 3:6] = R_WB @ -skew(p_BC)
    error = p_ref - p_WC
    return Task(J, cross(w_W, v_WC), kp * error + kd * (v_ref - v_WC), _targets(error, v_ref))


def foot_task(
    *, J_feet, J_feet_dot_v, rows, p_WF, v_WF, p_ref, v_ref, a_ref, kp: float, kd: float
) -> Task:
    """The swing feet (rows of the 12 feet coordinates) along their references:
    a = a_ref + Kp (p_ref - p) + Kd (v_ref - v)."""
    error = (p_ref - p_WF).reshape(-1)
    v_ref = v_ref.reshape(-1)
    xddot = a_ref.reshape(-1) + kp * error + kd * (v_ref - v_WF.reshape(-1))
    return Task(J_feet[rows], J_feet_dot_v[rows], xddot, _targets(error, v_ref))
