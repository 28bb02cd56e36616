"""Linear approximations of the friction cone |f_t| <= mu f_z (world axes), shared by the
convex MPC and the whole-body controller.

pyramid: |fx| <= mu fz and |fy| <= mu fz (MIT Cheetah's). It circumscribes the cone: a force
    at one of its corners is mu sqrt(2) fz tangential, 41 % past the cone.
octagon: the regular octagon inscribed in the cone's section, n_k . f_t <= mu cos(pi/8) fz
    for the 8 unit normals n_k at k pi/4. No force it admits leaves the cone, and along the
    axes it gives up only 8 % (cos(pi/8) = 0.924) of the pyramid's reach.
"""

import math

import numpy as np

FRICTION_CONES = ("pyramid", "octagon")


def check_friction_cone(cone: str, prefix: str):
    """Raises ValueError naming `prefix`friction_cone unless `cone` is one of FRICTION_CONES
    (the parameter dataclasses' validation)."""
    if cone not in FRICTION_CONES:
        raise ValueError(f"{prefix}friction_cone: must be one of {', '.join(FRICTION_CONES)}, "
                         f"got {cone!r}")


def _normals(cone: str) -> tuple:
    """(unit normals K x 2 of the faces, the face distance as a fraction of mu)."""
    if cone == "pyramid":
        return np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), 1.0
    if cone == "octagon":
        angles = np.arange(8) * (math.pi / 4)
        return np.stack([np.cos(angles), np.sin(angles)], axis=1), math.cos(math.pi / 8)
    raise ValueError(f"friction_cone: unknown {cone!r} (choose one of "
                     f"{', '.join(FRICTION_CONES)})")


def friction_rows(mu: float, cone: str) -> np.ndarray:
    """Rows A (K x 3) of A f <= 0 for one foot's force f = (fx, fy, fz)."""
    normals, reach = _normals(cone)
    return np.column_stack([normals, np.full(len(normals), -mu * reach)])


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
