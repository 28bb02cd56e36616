"""Ground-truth "estimator": the plant's own base and foot state, for ablations only.

It reads the simulated plant's state, which the real robot does not have, so a controller
using it is no longer driven only by sensors: the one exception to the rule that the
controller sees the plant through the sensor models only (docs/architecture.md, "The
Diagram"). Reports must name runs that use it as ground-truth estimation.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.estimation.kalman_step import NUM_LEGS, STATE_SIZE
from quad_drake.estimation.linear_kalman_filter import BASE_STATE_SIZE
from quad_drake.robot.index_maps import IndexMaps
from quad_drake.robot.model import Robot


class GroundTruthEstimator(LeafSystem):
    """GROUND TRUTH (not an estimator): the linear Kalman filter's ports, from the plant.

    .. pydrake_system::

        name: state_estimator_ground_truth
        input_ports:
        - plant_state
        output_ports:
        - base_state
        - foot_positions
        - covariance_diagonal

    plant_state: the plant's full state [q, v] (its state output port).
    base_state (13): quaternion wxyz of the floating base B in W, p_WB, w_WB in W, v_WB in W.
    foot_positions (12): p_WF of the foot frames (sphere centres), FR, FL, RR, RL.
    covariance_diagonal (18): zeros (the truth is certain).

    The outputs follow the input directly (no sampling, no delay); for ablations only.
    """

    def __init__(self, *, plant, model_instance, robot: Robot):
        super().__init__()
        self.set_name("state_estimator_ground_truth")
        self._plant = plant
        self._index_maps = IndexMaps(robot=robot, plant=plant, model_instance=model_instance)
        self._foot_frames = [
            plant.GetFrameByName(name, model_instance) for name in robot.foot_frame_names
        ]
        # A scratch context for the kinematics queries (a cache, not state of this system).
        self._plant_context = plant.CreateDefaultContext()
        self._nq = plant.num_positions()
        self.plant_state_input = self.DeclareVectorInputPort(
            "plant_state", plant.num_positions() + plant.num_velocities()
        )
        self.base_state_output = self.DeclareVectorOutputPort(
            "base_state", BASE_STATE_SIZE, self._calc_base_state
        )
        self.foot_positions_output = self.DeclareVectorOutputPort(
            "foot_positions", 3 * NUM_LEGS, self._calc_foot_positions
        )
        self.covariance_diagonal_output = self.DeclareVectorOutputPort(
            "covariance_diagonal",
            STATE_SIZE,
            self._calc_covariance_diagonal,
            prerequisites_of_calc={self.nothing_ticket()},
        )

    def _calc_base_state(self, context, output: BasicVector):
        state = self.plant_state_input.Eval(context)
        quaternion_wxyz, p_WB = self._index_maps.base_pose(state[: self._nq])
        start = self._index_maps.drake_v_base
        v = state[self._nq :]
        output.SetFromVector(
            np.concatenate(
                [quaternion_wxyz / np.linalg.norm(quaternion_wxyz), p_WB, v[start : start + 6]]
            )
        )

    def _calc_foot_positions(self, context, output: BasicVector):
        state = self.plant_state_input.Eval(context)
        self._plant.SetPositions(self._plant_context, state[: self._nq])
        output.SetFromVector(
            np.concatenate(
                [
                    frame.CalcPoseInWorld(self._plant_context).translation()
                    for frame in self._foot_frames
                ]
            )
        )

    def _calc_covariance_diagonal(self, context, output: BasicVector):
        output.SetFromVector(np.zeros(STATE_SIZE))
