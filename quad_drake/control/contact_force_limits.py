"""The limits on a stance foot's ground reaction force, shared by the convex MPC and the
whole-body controller: the friction pyramid |fx| <= mu fz, |fy| <= mu fz (world axes, MIT
Cheetah's linear approximation of the cone |f_t| <= mu fz) and fz_min <= fz <= fz_max.
The pyramid circumscribes the cone: a force at one of its corners is mu sqrt(2) fz
tangential, 41 % past the cone.
"""

import dataclasses

import numpy as np

from quad_drake.common.parameters import parameter, validate_fields


@dataclasses.dataclass
class ContactForceLimits:
    """friction_coefficient: mu of the pyramid (world axes); fz_min, fz_max [N]: bounds on a
    stance foot's vertical force (YAML key controller.force_limits)."""

    friction_coefficient: float = parameter(0.6, greater_than=0.0)
    fz_min: float = parameter(0.0, minimum=0.0, unit="N")
    fz_max: float = parameter(150.0, greater_than=0.0, unit="N")

    def validate(self, prefix: str = "controller.force_limits."):
        validate_fields(self, prefix)
        if self.fz_max <= self.fz_min:
            raise ValueError(
                f"{prefix}fz_max: must be > fz_min ({self.fz_min}), got {self.fz_max!r}"
            )

    def friction_rows(self) -> np.ndarray:
        """The pyramid's rows A (4 x 3) of A f <= 0 for one foot's force."""
        return friction_rows(self.friction_coefficient)

    def foot_constraint_rows(self):
        """(A, b) with A f <= b for one stance foot (foot_constraint_rows)."""
        return foot_constraint_rows(self.friction_rows(), self.fz_min, self.fz_max)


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
