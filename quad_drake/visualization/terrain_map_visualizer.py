"""Meshcat overlay of the elevation map (F5): known cells as a triangle mesh coloured by
traversability (green steppable, red not); the footstep planner's footholds as small
spheres, blue where the map put them and grey where the Raibert heuristic planned them
(Fig. 7); and the walking plane (eq. 6) as a thin translucent plate under the feet.
Published at `period`; Meshcat keeps the last objects in its HTML replay."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from quad_drake.terrain.terrain_map import ElevationMap, TerrainMapParams

PATH = "/terrain_map"


def map_mesh(terrain: ElevationMap, lift: float = 0.003):
    """(vertices 3xV, faces 3xF, colors 3xV) of the known cells, one flat quad each,
    `lift` above the map height so it shows over the terrain."""
    known = terrain.known()
    if not known.any():
        return None
    centers = terrain.cell_centers()[known]
    heights = terrain.height[known] + lift
    steppable = terrain.steppable_layer()[known]
    half = 0.5 * terrain.params.resolution
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    xy = centers[:, None, :] + corners[None]  # (cells, 4, 2)
    vertices = np.concatenate([xy, np.repeat(heights[:, None, None], 4, axis=1)], axis=2)
    base = 4 * np.arange(len(centers))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=0)
    color = np.where(steppable[:, None], [0.1, 0.8, 0.2], [0.9, 0.15, 0.1])
    colors = np.repeat(color, 4, axis=0)
    return vertices.reshape(-1, 3).T, faces.T, colors.T


def plane_pose(normal, offset, points) -> RigidTransform:
    """Pose of a plate on the plane n . p = offset: z along n, centred where the plane
    is under the points' mean (x, y)."""
    normal = np.asarray(normal, dtype=float)
    center = np.mean(np.asarray(points, dtype=float), axis=0)
    nz = normal[2] if abs(normal[2]) > 1e-6 else 1e-6
    center[2] = (offset - normal[0] * center[0] - normal[1] * center[1]) / nz
    return RigidTransform(RotationMatrix.MakeFromOneVector(normal, 2), center)


class TerrainMapVisualizer(LeafSystem):
    """.. pydrake_system::

        name: terrain_map_visualizer
        input_ports:
        - terrain_map
        - footholds
        - planned_footholds (optional)
        - walking_plane (optional)

    footholds, planned_footholds: 12 (world, FR FL RR RL); walking_plane: [unit normal,
    offset] (4, world).
    """

    def __init__(self, *, meshcat, period: float = 0.5):
        super().__init__()
        self.set_name("terrain_map_visualizer")
        self._meshcat = meshcat
        self.terrain_map_input = self.DeclareAbstractInputPort(
            "terrain_map", AbstractValue.Make(ElevationMap(TerrainMapParams()))
        )
        self.footholds_input = self.DeclareVectorInputPort("footholds", 12)
        self.planned_footholds_input = self.DeclareVectorInputPort("planned_footholds", 12)
        self.walking_plane_input = self.DeclareVectorInputPort("walking_plane", 4)
        for leg in range(4):
            meshcat.SetObject(f"{PATH}/foothold_{leg}", Sphere(0.015), Rgba(0.1, 0.3, 1.0, 0.9))
            meshcat.SetObject(f"{PATH}/planned_{leg}", Sphere(0.01), Rgba(0.5, 0.5, 0.5, 0.8))
        meshcat.SetObject(f"{PATH}/walking_plane", Box(0.45, 0.3, 0.002), Rgba(0.2, 0.8, 0.8, 0.35))
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context):
        mesh = map_mesh(self.terrain_map_input.Eval(context))
        if mesh is not None:
            vertices, faces, colors = mesh
            self._meshcat.SetTriangleColorMesh(f"{PATH}/cells", vertices, faces, colors)
        footholds = self.footholds_input.Eval(context).reshape(4, 3)
        for leg, p_WF in enumerate(footholds):
            self._meshcat.SetTransform(f"{PATH}/foothold_{leg}", RigidTransform(p_WF))
        if self.planned_footholds_input.HasValue(context):
            planned = self.planned_footholds_input.Eval(context).reshape(4, 3)
            for leg, p_WF in enumerate(planned):
                self._meshcat.SetTransform(f"{PATH}/planned_{leg}", RigidTransform(p_WF))
        if self.walking_plane_input.HasValue(context):
            plane = self.walking_plane_input.Eval(context)
            self._meshcat.SetTransform(
                f"{PATH}/walking_plane", plane_pose(plane[0:3], plane[3], footholds)
            )
