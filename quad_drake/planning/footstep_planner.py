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

from quad_drake.common.rotations import roll_pitch_yaw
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


def raibert_footholds(*, p_BH_shoulders, p_WB, yaw, v_WB, command, swing_remaining,
                      stance_duration, height, params, max_step):
    """Footholds p_WF (4x3) in world for every leg (used for the ones in swing).

    p_BH_shoulders: hip positions with the lateral thigh offset, in B (4x3).
    command: [vx, vy, wz] in the yaw frame. swing_remaining, stance_duration: per leg [s].
    """
    c, s = math.cos(yaw), math.sin(yaw)
    v_desired = np.array([c * command[0] - s * command[1], s * command[0] + c * command[1]])
    v = np.asarray(v_WB[:2], dtype=float)
    remaining = np.asarray(swing_remaining, dtype=float)
    # Hips at touchdown: moved by the commanded velocity, turned by the yaw rate.
    yaw_touchdown = yaw + command[2] * remaining
    ct, st = np.cos(yaw_touchdown), np.sin(yaw_touchdown)
    hip_x = ct * p_BH_shoulders[:, 0] - st * p_BH_shoulders[:, 1]
    hip_y = st * p_BH_shoulders[:, 0] + ct * p_BH_shoulders[:, 1]
    p_hip = p_WB[:2] + np.outer(remaining, v_desired) + np.stack([hip_x, hip_y], axis=1)
    step = (np.asarray(stance_duration)[:, None] / 2) * v + params.velocity_gain * (v - v_desired)
    if params.centrifugal:
        # 0.5 sqrt(h/g) (v x w_des), w_des = [0, 0, wz]: (vy wz, -vx wz).
        step += 0.5 * math.sqrt(max(height, 0.05) / GRAVITY) * command[2] * np.array(
            [v[1], -v[0]])
    length = np.linalg.norm(step, axis=1)
    step *= np.minimum(1.0, max_step / np.maximum(length, 1e-12))[:, None]
    footholds = np.zeros((4, 3))
    footholds[:, :2] = p_hip + step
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
        yaw = roll_pitch_yaw(base[0:4])[2]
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
