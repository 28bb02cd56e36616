"""The elevation-mapping system (F5): depth frames in, a robot-centric ElevationMap out.

Each frame's valid pixels are back-projected through the camera model, moved to the world
through the *estimated* base pose (so the map inherits the estimator's drift, as on the
robot) and fused (terrain_map.ElevationMap.fuse); the window follows the estimated base,
and known cells' variance grows between frames (the motion update).

Timing: the camera samples (renders) at k / rate_hz and the frame is fused half a period
later; the pose and feet used are the estimate's at the sample instant, latched then (with
the pose of the fusion instant, 50 ms later, every point of a frame taken while the body
pitched moved by that motion: 2-9 cm rms on the far treads when the A1 climbed).
"""

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F

from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.common.timing import timed
from quad_drake.sensors.depth_camera import DepthCameraParams
from quad_drake.terrain.terrain_map import ElevationMap, TerrainMapParams


def depth_to_points_W(depth, rays_C, X_WC, params: DepthCameraParams):
    """(points_W (N x 3), height variances (N)) of the valid pixels of a depth image
    (height x width), rays_C from DepthCameraParams.rays_C, X_WC as (R_WC 3x3, p_WC 3)."""
    depth = np.asarray(depth, dtype=float)
    valid = np.isfinite(depth) & (depth >= params.min_depth) & (depth <= params.max_depth)
    points_C = rays_C[valid] * depth[valid][:, None]
    R_WC, p_WC = X_WC
    points_W = points_C @ np.asarray(R_WC).T + np.asarray(p_WC)
    # The depth error is along the ray; its vertical share is what the height sees.
    direction_W = (
        rays_C[valid] / np.linalg.norm(rays_C[valid], axis=1, keepdims=True)
    ) @ np.asarray(R_WC).T
    sigma = np.maximum(params.depth_sigma(depth[valid]), 1e-4) * np.maximum(
        np.abs(direction_W[:, 2]), 0.1
    )
    return points_W, sigma**2


class TerrainMapper(LeafSystem):
    """Fuses depth frames into the elevation map (see module docstring).

    .. pydrake_system::

        name: terrain_mapper
        input_ports:
        - depth_image
        - base_state
        - foot_positions
        output_ports:
        - terrain_map

    depth_image: ImageDepth32F (the camera's, noisy); base_state: the estimate [quaternion
    wxyz, p_WB, w_WB, v_WB] (13); foot_positions: the estimate's p_WF (12): points within
    self_filter_radius of a foot are the robot's own leg, not terrain. terrain_map: the
    ElevationMap (abstract).
    """

    def __init__(
        self,
        *,
        camera: DepthCameraParams,
        params: TerrainMapParams,
        self_filter_radius: float = 0.06,
    ):
        super().__init__()
        self.set_name("terrain_mapper")
        camera.validate()
        params.validate()
        self._camera = camera
        self._params = params
        self._rays_C = camera.rays_C()
        X_BC = camera.X_BC()
        self._R_BC = X_BC.rotation().matrix()
        self._p_BC = X_BC.translation()
        self._period = 1.0 / camera.rate_hz
        self.depth_input = self.DeclareAbstractInputPort(
            "depth_image", Value(ImageDepth32F(camera.width, camera.height))
        )
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions", 12)
        self._self_filter_radius = self_filter_radius
        self._map = self.DeclareAbstractState(AbstractValue.Make(ElevationMap(params)))
        # The estimate at the camera's last sample instant: base state (13), feet (12), and
        # 1 if the feet were connected.
        self._frame_pose = self.DeclareDiscreteState(26)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._calc_latch_pose)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            self._period, 0.5 * self._period, timed("terrain_mapper")(self._calc_update)
        )
        self.terrain_map_output = self.DeclareStateOutputPort("terrain_map", self._map)

    def _calc_latch_pose(self, context, discrete_state):
        feet = (
            self.foot_positions_input.Eval(context)
            if self.foot_positions_input.HasValue(context)
            else None
        )
        discrete_state.get_mutable_vector(self._frame_pose).SetFromVector(
            np.concatenate(
                [
                    self.base_state_input.Eval(context),
                    np.zeros(12) if feet is None else feet,
                    [0.0 if feet is None else 1.0],
                ]
            )
        )

    def _calc_update(self, context, state):
        old = context.get_abstract_state(self._map).get_value()
        frame = context.get_discrete_state(self._frame_pose).get_value()
        base = frame[0:13]
        R_WB = rotation_from_quaternion(base[0:4])
        p_WB = base[4:7]
        terrain = ElevationMap(self._params)
        terrain.height, terrain.variance, terrain.origin = (
            old.height.copy(),
            old.variance.copy(),
            old.origin.copy(),
        )
        terrain.grow_variance(self._period)
        terrain.recenter(p_WB[:2])
        image = self.depth_input.Eval(context)
        depth = np.asarray(image.data, dtype=float).reshape(self._camera.height, self._camera.width)
        points, variances = depth_to_points_W(
            depth, self._rays_C, (R_WB @ self._R_BC, p_WB + R_WB @ self._p_BC), self._camera
        )
        if frame[25] > 0.5 and len(points):
            feet = frame[13:25].reshape(4, 3)
            near = np.min(np.linalg.norm(points[:, None, :] - feet[None], axis=2), axis=1)
            keep = near > self._self_filter_radius
            points, variances = points[keep], variances[keep]
        terrain.fuse(points, variances)
        terrain.steppable_cells()  # once per frame (10 Hz), not per planner query (500 Hz)
        state.get_mutable_abstract_state(self._map).set_value(terrain)
