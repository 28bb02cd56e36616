"""The terrain speed limit (ours, with perception): slower where the map shows steps.

The operator's command (vx, vy, wz) passes through unchanged, except while the elevation
map shows steps near the robot: when the known heights in the strip along the heading, from
STRIP_BEHIND behind the base to STRIP_AHEAD ahead of it and STRIP_HALF_WIDTH to either side,
differ by MIN_RISE or more, the horizontal speed |(vx, vy)| is scaled down to `max_speed`
(its direction kept; wz unchanged). The strip reaches past the hind shoulders, so the limit
holds until the hind feet are over the last riser.

Why: at 0.35 s per trot cycle a faster command makes longer strides than a 25 cm tread has
room for (docs/perception.md). The report's velocity tracking is against the operator's
command, so it shows the limit.
"""

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rotations import roll_pitch_yaw
from quad_drake.common.timing import timed
from quad_drake.terrain.terrain_map import ElevationMap, TerrainMapParams

MIN_RISE = 0.05
"""[m] The spread of mapped heights in the strip that counts as steps."""

STRIP_AHEAD = 1.0
"""[m] How far ahead of the base (along the heading) the strip reaches."""

STRIP_BEHIND = 0.3
"""[m] How far behind the base the strip reaches (past the hind shoulders)."""

STRIP_HALF_WIDTH = 0.15
"""[m] The strip's half width across the heading."""


@dataclasses.dataclass
class SpeedLimitParams:
    """max_speed [m/s]: the horizontal speed limit near mapped steps (0 = no limit; YAML key
    controller.speed_limit)."""

    max_speed: float = parameter(0.0, minimum=0.0, unit="m/s")

    def validate(self, prefix: str = "controller.speed_limit."):
        validate_fields(self, prefix)

    @property
    def enabled(self) -> bool:
        return self.max_speed > 0


def strip_rise(terrain: ElevationMap, p_WB, yaw: float) -> float:
    """The spread (max - min) of the known map heights in the strip around the heading of a
    base at p_WB (x, y) with that yaw; 0 when fewer than two cells of it are known."""
    step = terrain.params.resolution
    along = np.arange(-STRIP_BEHIND, STRIP_AHEAD + 0.5 * step, step)
    across = np.arange(-STRIP_HALF_WIDTH, STRIP_HALF_WIDTH + 0.5 * step, step)
    u, v = np.meshgrid(along, across, indexing="ij")
    c, s = math.cos(yaw), math.sin(yaw)
    xy = np.stack([p_WB[0] + c * u - s * v, p_WB[1] + s * u + c * v], axis=-1)
    heights = terrain.height_at(xy.reshape(-1, 2))
    heights = heights[np.isfinite(heights)]
    return float(np.ptp(heights)) if heights.size >= 2 else 0.0


class TerrainSpeedLimit(LeafSystem):
    """The operator's command, slowed near mapped steps (see module docstring).

    .. pydrake_system::

        name: speed_limit
        input_ports:
        - command
        - base_state
        - terrain_map
        output_ports:
        - command

    command (3): vx, vy [m/s] (yaw-aligned body frame), wz [rad/s]; the output is the same
    with |(vx, vy)| at most params.max_speed while the map shows steps in the strip.
    base_state (13): the estimator's quaternion wxyz, p_WB, w_WB, v_WB.
    terrain_map: the elevation map (terrain/terrain_map.py); unknown cells do not count.
    """

    def __init__(self, *, params: SpeedLimitParams):
        super().__init__()
        params.validate()
        self.set_name("speed_limit")
        self._params = params
        self.command_input = self.DeclareVectorInputPort("command", 3)
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.terrain_map_input = self.DeclareAbstractInputPort(
            "terrain_map", AbstractValue.Make(ElevationMap(TerrainMapParams()))
        )
        self.command_output = self.DeclareVectorOutputPort(
            "command", 3, timed("speed_limit")(self._calc_command)
        )

    def _calc_command(self, context, output: BasicVector):
        command = np.array(self.command_input.Eval(context), dtype=float)
        speed = math.hypot(command[0], command[1])
        if speed > self._params.max_speed:
            base_state = np.asarray(self.base_state_input.Eval(context))
            yaw = roll_pitch_yaw(base_state[0:4])[2]
            rise = strip_rise(self.terrain_map_input.Eval(context), base_state[4:6], yaw)
            if rise >= MIN_RISE:
                command[0:2] *= self._params.max_speed / speed
        output.SetFromVector(command)
