"""Small rotation helpers for 500 Hz callbacks (numpy on 3-vectors and 4x3 arrays; the
quaternion's rotation compiled).

Drake's RotationMatrix(Quaternion(...)) and np.cross cost microseconds each on tiny arrays;
these closed forms cost a fraction of that and are shared by every controller component.
"""

import math

import numpy as np

from quad_drake.common.compiled import kernel


@kernel
def rotation_from_quaternion(quaternion_wxyz):
    """R_WB (3x3) from a quaternion wxyz (a float array, normalised here; compiled, so the
    estimator's kernel calls it too)."""
    unit = quaternion_wxyz / np.sqrt(np.sum(quaternion_wxyz**2))
    w, x, y, z = unit[0], unit[1], unit[2], unit[3]
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    return R


def roll_pitch_yaw(quaternion_wxyz) -> np.ndarray:
    """[roll, pitch, yaw] with R = Rz(yaw) Ry(pitch) Rx(roll) (Drake's RollPitchYaw)."""
    w, x, y, z = np.asarray(quaternion_wxyz, dtype=float) / np.linalg.norm(quaternion_wxyz)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def cross_rows(w, points) -> np.ndarray:
    """w x p for each row p of points (n x 3)."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    return np.stack([w[1] * z - w[2] * y, w[2] * x - w[0] * z, w[0] * y - w[1] * x], axis=1)


def cross(a, b) -> np.ndarray:
    """a x b for two 3-vectors."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def rotation_from_roll_pitch_yaw(roll, pitch, yaw) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (Drake's RollPitchYaw)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def skew(vector) -> np.ndarray:
    """[v]x, the matrix with [v]x u = v x u."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
