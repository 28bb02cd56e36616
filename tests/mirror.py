"""The left-right mirror (y -> -y) that the symmetry tests apply to a controller's inputs
and outputs. Legs swap FR <-> FL and RR <-> RL; a position, velocity or force flips its y.
In a 12-state [roll, pitch, yaw, p, w, v] roll, yaw, p_y, w_x, w_z and v_y flip (Euler
angles and the angular velocity, a pseudovector, about x and z change sign, those about y
do not). A1 joints: the hip angle flips (every hip axis points along +x), thigh and calf
do not."""

import numpy as np

MIRRORED_LEGS = [1, 0, 3, 2]
MIRROR_VECTOR = np.array([1.0, -1.0, 1.0])
MIRROR_STATE = np.array([-1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1], dtype=float)
MIRROR_JOINTS = np.array([-1.0, 1.0, 1.0])


def mirror_legs(per_leg):
    """Mirrors a (..., 4, 3) array of per-leg vectors."""
    return np.asarray(per_leg)[..., MIRRORED_LEGS, :] * MIRROR_VECTOR


def mirror_joints(joints):
    """Mirrors 12 joint values (positions, velocities or torques), legs in project order."""
    return (np.asarray(joints).reshape(4, 3)[MIRRORED_LEGS] * MIRROR_JOINTS).reshape(12)
