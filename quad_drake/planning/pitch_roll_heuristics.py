"""Velocity heuristics on the pitch / roll references (paper section 3.3), added by
``walking_plane.walking_plane_reference`` to the angles of eq. 7-8 that keep the body
parallel to the walking plane.

The velocity heuristics (section 3.3) add ``k_vx vx_d + k_ox`` to pitch* and
``k_vy vy_d + k_oy`` to roll*, with the desired velocity in the yaw frame (the operator's
command [vx, vy]) and angles in radians, in the same (Drake) signs as eq. 7-8 (the sign
conventions: ``walking_plane``'s module docstring). The defaults are the paper's A1 values;
they were identified on the paper's robot and controller, so re-identify them for this one
(``apps/identify_heuristics.py``).
"""

import dataclasses
from typing import NamedTuple

from quad_drake.common.parameters import parameter, validate_fields

# Paper section 3.3, A1 values: pitch [rad] = K_VX [rad s/m] * vx_d [m/s] + K_OX [rad], ...
PAPER_K_VX = 0.072
PAPER_K_OX = 0.047
PAPER_K_VY = -0.33
PAPER_K_OY = 0.00027


class PitchRoll(NamedTuple):
    """Angles [rad] in Drake's RollPitchYaw convention (pitch > 0 nose down, roll > 0 left
    side up). Note the order: (pitch, roll)."""

    pitch: float
    roll: float


def velocity_heuristics(
    v_desired_Y,
    k_vx: float = PAPER_K_VX,
    k_ox: float = PAPER_K_OX,
    k_vy: float = PAPER_K_VY,
    k_oy: float = PAPER_K_OY,
) -> PitchRoll:
    """Section 3.3: (pitch offset, roll offset) [rad] = (k_vx vx_d + k_ox, k_vy vy_d + k_oy)
    for the desired velocity [m/s] in the yaw frame (v_desired_Y[:2]; the operator's
    command [vx, vy, wz] may be passed as is). Added to eq. 7-8's angles (Drake signs)."""
    return PitchRoll(float(k_vx * v_desired_Y[0] + k_ox), float(k_vy * v_desired_Y[1] + k_oy))


@dataclasses.dataclass
class PitchRollHeuristics:
    """Velocity heuristics on the pitch/roll references (paper section 3.3):
    pitch += k_vx vx_d + k_ox, roll += k_vy vy_d + k_oy; k_vx, k_vy [rad s/m], k_ox, k_oy
    [rad], desired velocity in the yaw frame, Drake RollPitchYaw signs. Defaults: the
    paper's A1 values."""

    # (Bounds well past any identified value: a larger one is degrees, not radians.)
    k_vx: float = parameter(PAPER_K_VX, minimum=-1.0, maximum=1.0, unit="rad s/m")
    k_ox: float = parameter(PAPER_K_OX, minimum=-0.35, maximum=0.35, unit="rad")
    k_vy: float = parameter(PAPER_K_VY, minimum=-1.0, maximum=1.0, unit="rad s/m")
    k_oy: float = parameter(PAPER_K_OY, minimum=-0.35, maximum=0.35, unit="rad")

    def validate(self, prefix: str = "controller.heuristics"):
        validate_fields(self, prefix + ".")

    def offsets(self, v_desired_Y) -> PitchRoll:
        """(pitch offset, roll offset) [rad] for the desired velocity in the yaw frame."""
        return velocity_heuristics(v_desired_Y, self.k_vx, self.k_ox, self.k_vy, self.k_oy)
