"""The blind stair model (F8): the flight learnt from the feet, as an elevation map.

`StairModel` runs the inference of `stair_inference` every control period on the
estimator's feet and the contacts, and turns the flight it holds into the same
`ElevationMap` the head camera's mapper gives (`flight_map`), so the footstep planner,
the touchdown gate and the speed limit use it as they use a camera's map: footholds on
the predicted tread at its predicted height and off the predicted noses (a riser's
uncertainty is a ramp, unsteppable), swings that rise over a predicted riser before they
move, and a higher apex over it. Beyond what the model knows (its frontier) the map
guesses that the last level continues, with GUESSED_VARIANCE: there the planner keeps
its blind swing and the touchdown gate stays open.
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.rotations import roll_pitch_yaw
from quad_drake.common.timing import timed
from quad_drake.robot.model import Robot
from quad_drake.terrain import stair_inference
from quad_drake.terrain.terrain_map import (
    GUESSED_VARIANCE,
    ElevationMap,
    MapFilter,
    TerrainMapParams,
)

MAP_PERIOD = 0.05
"""[s] How often the model's map is redrawn (the inference runs every control period)."""

MODEL_VARIANCE = 1e-4
"""[m^2] The variance of the cells the model knows (1 cm: the estimator's feet)."""

MODEL_FILTER = MapFilter(normal_radius=0.02, edge_margin=0.02)
"""The model map's traversability: its heights are noiseless, so the normals need no
averaging (a camera's map needs 4 cm against depth noise); unsteppable are the risers'
ramps and 2 cm either side."""

FLIGHT_RISERS = stair_inference.MAX_RISERS + 2
"""The risers the flight output carries: found, then predicted."""

FLIGHT_SIZE = 7 + 2 * FLIGHT_RISERS
"""The flight output's size (see StairModel)."""


@dataclasses.dataclass
class StairModelParams:
    """The blind stair model (YAML key controller.stair_model).

    enabled: learn the flight from the feet and give the planner its map (ours, F8).
    prior_tread [m], prior_tread_sigma [m]: the tread assumed, and its uncertainty, until
    two risers have been found.
    """

    enabled: bool = False
    prior_tread: float = parameter(0.28, greater_than=0.0, unit="m")
    prior_tread_sigma: float = parameter(0.05, greater_than=0.0, unit="m")

    def validate(self, prefix: str = "controller.stair_model."):
        validate_fields(self, prefix)


def flight_map(flight: stair_inference.Flight, direction, params: TerrainMapParams, center_xy):
    """The ElevationMap (window centred on center_xy, world) of a flight along `direction`
    (unit xy): its heights where the model knows (variance MODEL_VARIANCE), and beyond the
    frontier the last level, guessed (variance GUESSED_VARIANCE)."""
    terrain = ElevationMap(params, center_xy=center_xy, map_filter=MODEL_FILTER)
    stations = terrain.cell_centers() @ np.asarray(direction, dtype=float)
    heights = flight.height_at(stations)
    beyond = stations > flight.frontier
    if beyond.any():
        heights[beyond] = flight.height_at(np.array([flight.frontier]))[0]
    terrain.height = heights
    terrain.variance = np.where(beyond, GUESSED_VARIANCE, MODEL_VARIANCE)
    return terrain


class StairModel(LeafSystem):
    """The flight of stairs inferred from the feet (module docstring; stair_inference).

    .. pydrake_system::

        name: stair_model
        input_ports:
        - base_state
        - foot_positions
        - contact
        - detected_contact
        output_ports:
        - terrain_map
        - flight

    base_state: the estimate [quaternion wxyz, p_WB, w_WB, v_WB] (13); foot_positions: the
    estimate's p_WF (12, FR FL RR RL); contact: the gait's planned stance (4);
    detected_contact: the foot sensors' (4). A foot stands when both say so.
    terrain_map: the flight as an ElevationMap (abstract, redrawn every MAP_PERIOD around
    the base). flight (FLIGHT_SIZE): [d_x, d_y, risers found, frontier [m], rise [m],
    tread [m], level 0's height [m], then the stations [m] along d of FLIGHT_RISERS risers,
    found then predicted, then the level height [m] after each; NaN past the last].
    """

    def __init__(
        self,
        *,
        robot: Robot,
        params: StairModelParams,
        map_params: TerrainMapParams,
        period: float = CONTROL_PERIOD,
    ):
        super().__init__()
        self.set_name("stair_model")
        params.validate()
        self._params = params
        self._map_params = map_params
        self._foot_radius = robot.foot_radius
        self._period = period
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions", 12)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        self.detected_contact_input = self.DeclareVectorInputPort("detected_contact", 4)
        self._model = self.DeclareDiscreteState(stair_inference.STATE_SIZE)
        self._map = self.DeclareAbstractState(AbstractValue.Make(ElevationMap(map_params)))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period, 0.0, timed("stair_model")(self._calc_observe)
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            MAP_PERIOD, 0.0, timed("stair_model")(self._calc_map)
        )
        self.terrain_map_output = self.DeclareStateOutputPort("terrain_map", self._map)
        self.flight_output = self.DeclareVectorOutputPort(
            "flight", FLIGHT_SIZE, self._calc_flight, {self.xd_ticket()}
        )

    def _calc_observe(self, context, discrete_state):
        model = context.get_discrete_state(self._model).get_value()
        feet = self.foot_positions_input.Eval(context)
        if not model[stair_inference.DIRECTION].any():
            # The first tick starts the model from the estimate (initialised by then).
            yaw = roll_pitch_yaw(self.base_state_input.Eval(context)[0:4])[2]
            model = stair_inference.initial_state(yaw, feet, self._foot_radius)
        touching = self.detected_contact_input.Eval(context) > 0.5
        standing = touching & (self.contact_input.Eval(context) > 0.5)
        discrete_state.get_mutable_vector(self._model).SetFromVector(
            stair_inference.observe(
                model, feet, standing, touching, self._foot_radius, self._period
            )
        )

    def _flight(self, context):
        model = context.get_discrete_state(self._model).get_value()
        if not model[stair_inference.DIRECTION].any():
            model = stair_inference.initial_state(0.0, np.zeros(12), self._foot_radius)
        return model, stair_inference.risers(
            model,
            prior_tread=self._params.prior_tread,
            prior_tread_sigma=self._params.prior_tread_sigma,
            foot_radius=self._foot_radius,
        )

    def _calc_map(self, context, state):
        model, flight = self._flight(context)
        if not model[stair_inference.DIRECTION].any():
            return  # not started: the map stays empty (the planner is blind)
        terrain = flight_map(
            flight,
            model[stair_inference.DIRECTION],
            self._map_params,
            self.base_state_input.Eval(context)[4:6],
        )
        terrain.steppable_cells()  # once per map, not per planner query
        state.get_mutable_abstract_state(self._map).set_value(terrain)

    def _calc_flight(self, context, output):
        model, flight = self._flight(context)
        output.SetFromVector(flight_vector(flight, model[stair_inference.DIRECTION]))


def flight_vector(flight: stair_inference.Flight, direction) -> np.ndarray:
    """The flight output (StairModel's docstring) of a flight along direction."""
    stations = np.full(FLIGHT_RISERS, np.nan)
    heights = np.full(FLIGHT_RISERS, np.nan)
    count = min(len(flight.stations), FLIGHT_RISERS)
    stations[:count] = flight.stations[:count]
    heights[:count] = flight.heights[:count]
    return np.concatenate(
        [
            direction,
            [flight.found, flight.frontier, flight.rise, flight.tread, flight.ground],
            stations,
            heights,
        ]
    )
