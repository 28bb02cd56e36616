"""Where the robot starts: a crouch with its feet on the terrain beneath its footprint."""

import dataclasses
import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from quad_drake.robot.leg_kinematics import inverse_kinematics


@dataclasses.dataclass
class InitialState:
    """x, y [m], yaw_deg: base position and heading on the terrain.
    crouch_fraction: start base height as a fraction of the nominal standing height (the
    stand controller rises from there); 1.0 starts standing."""

    x: float = 0.0
    y: float = 0.0
    yaw_deg: float = 0.0
    crouch_fraction: float = 0.6

    def validate(self):
        if not 0.3 <= self.crouch_fraction <= 1.0:
            raise ValueError("initial_state.crouch_fraction: must be in [0.3, 1.0]")


def initial_configuration(robot, terrain, initial: InitialState):
    """(X_WB, joint angles in project order) with every foot on the terrain.

    The feet go to the nominal footprint (rotated by yaw) at the terrain height beneath
    each; the level base sits at crouch_fraction of the nominal height above the highest of
    them (so the leg on a step is the most bent, not folded past its limit).
    """
    yaw = math.radians(initial.yaw_deg)
    R_WB = RollPitchYaw(0.0, 0.0, yaw).ToRotationMatrix()
    p_WB_xy = np.array([initial.x, initial.y, 0.0])
    footprint_W = p_WB_xy + (R_WB.matrix() @ robot.nominal_p_BF.T).T
    foot_ground = terrain.height_at(footprint_W[:, 0], footprint_W[:, 1])
    leg_height = (robot.nominal_base_height - robot.foot_radius) * initial.crouch_fraction
    base_z = float(foot_ground.max()) + leg_height
    p_WB = np.array([initial.x, initial.y, base_z])
    p_WF = footprint_W.copy()
    p_WF[:, 2] = foot_ground + robot.foot_radius
    p_BF = (R_WB.inverse().matrix() @ (p_WF - p_WB).T).T
    return RigidTransform(R_WB, p_WB), inverse_kinematics(robot, p_BF)
