"""The friction pyramid |fx| <= mu fz, |fy| <= mu fz (world axes, MIT Cheetah's linear
approximation of the cone |f_t| <= mu fz), shared by the convex MPC and the whole-body
controller. It circumscribes the cone: a force at one of its corners is mu sqrt(2) fz
tangential, 41 % past the cone.
"""

import numpy as np


def friction_rows(mu: float) -> np.ndarray:
    """Rows A (4 x 3) of A f <= 0 for one foot's force f = (fx, fy, fz)."""
    return np.array([[1.0, 0.0, -mu], [-1.0, 0.0, -mu], [0.0, 1.0, -mu], [0.0, -1.0, -mu]])


def foot_constraint_rows(rows, fz_min: float, fz_max: float):
    """(A, b) with A f <= b for one stance foot: the cone's rows (friction_rows), then
    fz <= fz_max and -fz <= -fz_min."""
    A = np.vstack([rows, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
    b = np.concatenate([np.zeros(len(rows)), [fz_max, -fz_min]])
    return A, b


def friction_violation(forces, rows) -> np.ndarray:
    """Per force (N x 3): how far [N] it lies outside the cone rows (friction_rows) allow
    (<= 0 inside)."""
    f = np.asarray(forces, dtype=float).reshape(-1, 3)
    return (f @ np.asarray(rows).T).max(axis=1)


def clip_into_cone(forces, rows) -> np.ndarray:
    """The forces (N x 3) with each tangential part scaled down into what the cone rows
    (friction_rows) allow at its fz (fz >= 0 unchanged); removes a solver's residual
    violation."""
    f = np.array(forces, dtype=float).reshape(-1, 3)
    rows = np.asarray(rows)
    extent = f[:, :2] @ rows[:, :2].T
    allowed = np.maximum(f[:, 2:3], 0.0) * -rows[:, 2]
    scale = np.where(extent > allowed, allowed / np.maximum(extent, 1e-12), 1.0).min(axis=1)
    f[:, :2] *= scale[:, None]
    return f
