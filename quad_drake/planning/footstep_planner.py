"""Footholds by the Raibert heuristic, paper equation (10), as in MIT's convex MPC:

    p_f = p_hip(t_td) + (dt_stance / 2) v + k (v - v_des) + 0.5 sqrt(h / g) (v x w_des)

p_hip(t_td) is the hip's position when the foot will touch down: the hip offset rotated by
the yaw the body will have turned (yaw rate w_z) and moved by the commanded velocity over
the remaining swing. The step is clamped to a fraction of the leg's reach (from the model)
around the hip. Heights: blind, the foothold takes the mean height of the stance feet (F5
replaces it with the elevation map).
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.timing import timed

GRAVITY = 9.81


@dataclasses.dataclass
class FootstepPlannerParams:
    """velocity_gain (k) [s]: feedback on the velocity error. max_step_fraction: clamp of
    |p_f - p_hip|_xy as a fraction of the leg's reach (thigh + calf length)."""

    velocity_gain: float = 0.03
    max_step_fraction: float = 0.35
    centrifugal: bool = True

    def validate(self):
        if not 0 < self.max_step_fraction <= 1:
            raise ValueError("controller.footstep.max_step_fraction: must be in (0, 1]")


def _rotation_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def raibert_footholds(*, p_BH_shoulders, p_WB, yaw, v_WB, command, swing_remaining,
                      stance_duration, height, params, max_step):
    """Footholds p_WF (4x3) in world for every leg (used for the ones in swing).

    p_BH_shoulders: hip positions with the lateral thigh offset, in B (4x3).
    command: [vx, vy, wz] in the yaw frame. swing_remaining, stance_duration: per leg [s].
    """
    R_yaw = _rotation_z(yaw)
    v_desired_W = R_yaw @ np.array([command[0], command[1], 0.0])
    v = np.array([v_WB[0], v_WB[1], 0.0])
    footholds = np.zeros((4, 3))
    for leg in range(4):
        remaining = swing_remaining[leg]
        yaw_at_touchdown = yaw + command[2] * remaining
        p_hip = (p_WB + v_desired_W * remaining
                 + _rotation_z(yaw_at_touchdown) @ p_BH_shoulders[leg])
        step = stance_duration[leg] / 2 * v + params.velocity_gain * (v - v_desired_W)
        if params.centrifugal:
            step += 0.5 * math.sqrt(max(height, 0.05) / GRAVITY) * np.cross(
                v, np.array([0.0, 0.0, command[2]]))
        length = np.linalg.norm(step[:2])
        if length > max_step:
            step[:2] *= max_step / length
        footholds[leg] = p_hip + step
        footholds[leg, 2] = 0.0
    return footholds


class FootstepPlanner(LeafSystem):
    """Raibert footholds (eq. 10) for the legs in swing.

    .. pydrake_system::

        name: footstep_planner
        input_ports:
        - base_state
        - command
        - contact
        - swing_progress
        - swing_duration
        - stance_duration
        - foot_positions
        output_ports:
        - footholds

    base_state: [quaternion wxyz, p_WB, w_WB (W), v_WB (W)] (13); footholds: p_WF per leg
    (12, world, FR FL RR RL); a stance leg's foothold is where its foot is.
    """

    def __init__(self, *, robot, params: FootstepPlannerParams):
        super().__init__()
        self.set_name("footstep_planner")
        self._params = params
        shoulders = robot.p_BH.copy()
        shoulders[:, 1] += [leg.thigh_offset_y for leg in robot.legs]
        self._p_BH_shoulders = shoulders
        self._max_step = params.max_step_fraction * robot.max_leg_reach
        self._height = robot.nominal_base_height
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.command_input = self.DeclareVectorInputPort("command", 3)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        self.swing_progress_input = self.DeclareVectorInputPort("swing_progress", 4)
        self.swing_duration_input = self.DeclareVectorInputPort("swing_duration", 4)
        self.stance_duration_input = self.DeclareVectorInputPort("stance_duration", 4)
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions", 12)
        self.footholds_output = self.DeclareVectorOutputPort(
            "footholds", 12, timed("footstep_planner")(self._calc_footholds))

    def _calc_footholds(self, context, output: BasicVector):
        base = self.base_state_input.Eval(context)
        w, x, y, z = base[0:4]
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        contact = self.contact_input.Eval(context)
        remaining = (1.0 - self.swing_progress_input.Eval(context)) \
            * self.swing_duration_input.Eval(context)
        feet = self.foot_positions_input.Eval(context).reshape(4, 3)
        footholds = raibert_footholds(
            p_BH_shoulders=self._p_BH_shoulders, p_WB=base[4:7], yaw=yaw, v_WB=base[10:13],
            command=self.command_input.Eval(context), swing_remaining=remaining,
            stance_duration=self.stance_duration_input.Eval(context), height=self._height,
            params=self._params, max_step=self._max_step)
        stance = contact > 0.5
        ground = feet[stance, 2].mean() if stance.any() else feet[:, 2].min()
        footholds[:, 2] = ground
        footholds[stance] = feet[stance]
        output.SetFromVector(footholds.reshape(12))
