"""Meshcat overlay of the elevation map (F5): known cells as a triangle mesh coloured by
traversability (green steppable, red not), and the footstep planner's footholds as small
spheres. Published at `period`; Meshcat keeps the last objects in its HTML replay."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Rgba, Sphere
from pydrake.math import RigidTransform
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
    xy = centers[:, None, :] + corners[None]                        # (cells, 4, 2)
    vertices = np.concatenate([xy, np.repeat(heights[:, None, None], 4, axis=1)], axis=2)
    base = 4 * np.arange(len(centers))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=0)
    color = np.where(steppable[:, None], [0.1, 0.8, 0.2], [0.9, 0.15, 0.1])
    colors = np.repeat(color, 4, axis=0)
    return vertices.reshape(-1, 3).T, faces.T, colors.T


class TerrainMapVisualizer(LeafSystem):
    """.. pydrake_system::

        name: terrain_map_visualizer
        input_ports:
        - terrain_map
        - footholds
    """

    def __init__(self, *, meshcat, period: float = 0.5):
        super().__init__()
        self.set_name("terrain_map_visualizer")
        self._meshcat = meshcat
        self.terrain_map_input = self.DeclareAbstractInputPort(
            "terrain_map", AbstractValue.Make(ElevationMap(TerrainMapParams())))
        self.footholds_input = self.DeclareVectorInputPort("footholds", 12)
        for leg in range(4):
            meshcat.SetObject(f"{PATH}/foothold_{leg}", Sphere(0.015), Rgba(0.1, 0.3, 1.0, 0.9))
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context):
        mesh = map_mesh(self.terrain_map_input.Eval(context))
        if mesh is not None:
            vertices, faces, colors = mesh
            self._meshcat.SetTriangleColorMesh(f"{PATH}/cells", vertices, faces, colors)
        footholds = self.footholds_input.Eval(context).reshape(4, 3)
        for leg, p_WF in enumerate(footholds):
            self._meshcat.SetTransform(f"{PATH}/foothold_{leg}", RigidTransform(p_WF))
