"""Joint encoders: the 12 joint angles and rates, in project order, from the plant state."""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.timing import timed


@dataclasses.dataclass
class JointEncoderParams:
    """resolution [rad]: angle quantisation step (0 = exact). The A1's motors report the
    output-shaft angle through a 15-bit encoder on the rotor side, i.e. far below 1e-4 rad
    at the joint; the default leaves the angle exact and lets F2's noise model add more."""

    resolution: float = 0.0

    def validate(self):
        if self.resolution < 0:
            raise ValueError("sensors.encoders.resolution: must be >= 0")


class JointEncoders(LeafSystem):
    """Reads joint angles and rates the way the robot's motor drivers report them.

    .. pydrake_system::

        name: joint_encoders
        input_ports:
        - plant_state
        output_ports:
        - joint_positions
        - joint_velocities

    Both outputs are 12-vectors in project order (FR, FL, RR, RL; hip, thigh, calf).
    """

    def __init__(self, *, index_maps, params: JointEncoderParams):
        super().__init__()
        self.set_name("joint_encoders")
        self._index_maps = index_maps
        self._resolution = params.resolution
        self.plant_state_input = self.DeclareVectorInputPort(
            "plant_state", index_maps.nq + index_maps.nv
        )
        self.joint_positions_output = self.DeclareVectorOutputPort(
            "joint_positions", 12, timed("joint_encoders")(self._calc_joint_positions)
        )
        self.joint_velocities_output = self.DeclareVectorOutputPort(
            "joint_velocities", 12, self._calc_joint_velocities
        )

    def _calc_joint_positions(self, context, output: BasicVector):
        x = self.plant_state_input.Eval(context)
        q = self._index_maps.joint_positions(x[: self._index_maps.nq])
        if self._resolution > 0:
            q = np.round(q / self._resolution) * self._resolution
        output.SetFromVector(q)

    def _calc_joint_velocities(self, context, output: BasicVector):
        x = self.plant_state_input.Eval(context)
        output.SetFromVector(self._index_maps.joint_velocities(x[self._index_maps.nq :]))
