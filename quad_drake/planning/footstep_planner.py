"""The footstep planner (`FootstepPlanner`): footholds for the legs in swing by the Raibert
heuristic, paper equation (10), as in MIT's convex MPC, with follow the leader and, with a
map, the adaptation of paper Fig. 7. The pure functions are in quad_drake.planning.footholds
(its module docstring: the equation, follow the leader, the map's adaptation); this module
holds their parameters, constants and state.

Heights, blind: `foothold_height` stance_mean (the mean height of the stance feet, MIT's
choice) or liftoff (the foot's own lift-off height); F5 replaces it with the elevation map.

Follow the leader (`follow_the_leader`, ours, not the paper's): a hind foot in swing whose
Raibert point lies within SNAP_RADIUS of one of the last LEADER_HISTORY touchdowns of the
front foot on its side steps there instead (x, y and z; `footholds.follow_the_leader`). And
since such a foothold's height is known, its swing needs only KNOWN_FOOTHOLD_CLEARANCE above
the higher end (output swing_heights; -1 = the leg controller's own, blind, swing height).

Blocked swings (`blocked_distance`, ours): a swing that touches down farther than that
from its foothold met something it could not see (a block's face); that leg's next swing
rises first (BLOCKED_LIFT_FRACTION) to BLOCKED_SWING_HEIGHT, so a blind foot stepping
onto an unseen block does not hit its face again and again.

Foothold adaptation (perception, F5, paper Fig. 7), when the optional terrain_map input is
connected: a swing leg's Raibert point moves to the nearest steppable map cell within
SEARCH_RADIUS, at the map's height (`footholds.adapt_footholds`), and its swing apex clears
the highest known cell on the straight line from the foot's lift-off point to the foothold
by MAP_CLEARANCE (`footholds.path_clearance`); a swing with a mapped riser within
STEP_LIFT_DISTANCE of its lift-off rises before it moves (`footholds.riser_distance`).
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.rotations import roll_pitch_yaw
from quad_drake.common.timing import timed
from quad_drake.planning.footholds import (
    LEADER_OF,
    adapt_footholds,
    follow_the_leader,
    path_clearance,
    path_guessed,
    raibert_footholds,
    riser_distance,
)
from quad_drake.robot.model import Robot
from quad_drake.terrain.terrain_map import ElevationMap, TerrainMapParams

# Blind foothold heights: the mean height of the stance feet (MIT's flat-ground
# assumption), or the swing foot's own lift-off height (the ground continues as it was;
# early contact finds a higher tread, reaching down a lower one).
FOOTHOLD_HEIGHTS = ("stance_mean", "liftoff")

SNAP_RADIUS = 0.08
"""[m] Follow the leader: a hind foot's Raibert point within this of one of its leader's
last touchdowns (horizontally) snaps to it."""

LEADER_HISTORY = 4
"""Follow the leader: how many of each front foot's touchdowns are kept."""

KNOWN_FOOTHOLD_CLEARANCE = 0.08
"""[m] The swing apex above a foothold whose height is known (snapped)."""

SEARCH_RADIUS = 0.15
"""[m] With a map: the radius of the steppable-foothold search (paper Fig. 7)."""

MAP_CLEARANCE = 0.05
"""[m] With a map: the swing apex above the highest mapped cell on the way."""

STEP_LIFT_FRACTION = 0.2
"""With a map: the lift fraction of a swing with a mapped riser (3 cm or more above its
lift-off) within STEP_LIFT_DISTANCE of its lift-off (it rises before it moves)."""

STEP_LIFT_DISTANCE = 0.10
"""[m] See STEP_LIFT_FRACTION."""

BLOCKED_LIFT_FRACTION = 0.35
"""With blocked_distance: the lift fraction of the swing after a blocked one."""

BLOCKED_SWING_HEIGHT = 0.15
"""[m] With blocked_distance: the apex of the swing after a blocked one."""

LATCH_PROGRESS = 0.5
"""The swing progress from which a foothold keeps to the height (tread) it had then."""

TOUCHDOWN_TOLERANCE = 0.05
"""[m] The touchdown_gate output's: a sole higher than this above the mapped ground under
the foot's centre is not on the ground."""


@dataclasses.dataclass
class FootstepPlannerParams:
    """The footstep planner's parameters (YAML key controller.footstep).

    velocity_gain (k) [s]: feedback on the velocity error (eq. 10). max_step_fraction: clamp
    of |p_f - p_hip|_xy as a fraction of the leg's reach (thigh + calf length).
    foothold_height: blind footholds at the stance feet's mean height (MIT's) or at the
    swing foot's own lift-off height. follow_the_leader: hind feet snap to their leader's
    touchdowns (module docstring). step_lift_fraction_at_riser: with a map, the lift
    fraction of a foot lifting off against a mapped riser, interpolated linearly to
    STEP_LIFT_FRACTION at STEP_LIFT_DISTANCE. blocked_distance [m] (0 = off): a swing that
    touches down this far short of its foothold met something unseen (module docstring).
    """

    velocity_gain: float = parameter(0.03, minimum=0.0, unit="s")
    max_step_fraction: float = parameter(0.35, greater_than=0.0, maximum=1.0)
    foothold_height: str = "stance_mean"
    follow_the_leader: bool = False
    step_lift_fraction_at_riser: float = parameter(0.2, minimum=0.0, less_than=0.5)
    blocked_distance: float = parameter(0.0, minimum=0.0, unit="m")

    def validate(self, prefix: str = "controller.footstep."):
        validate_fields(self, prefix)
        if self.foothold_height not in FOOTHOLD_HEIGHTS:
            raise ValueError(
                f"{prefix}foothold_height: unknown {self.foothold_height!r} "
                f"(choose one of {', '.join(FOOTHOLD_HEIGHTS)})"
            )


class FootstepPlanner(LeafSystem):
    """Raibert footholds (eq. 10) for the legs in swing.

    .. pydrake_system::

        name: footstep_planner
        input_ports:
        - base_state
        - command
        - contact
        - swing_progress
        - swing_duration
        - stance_duration
        - foot_positions
        - terrain_map (optional)
        output_ports:
        - footholds
        - swing_heights
        - swing_lift_fractions
        - planned_footholds
        - touchdown_gate

    base_state: [quaternion wxyz, p_WB, w_WB (W), v_WB (W)] (13); footholds: p_WF per leg
    (12, world, FR FL RR RL); a stance leg's foothold is where its foot is;
    planned_footholds: the same before the map's adaptation (for the overlay).
    touchdown_gate (4): 0 for a swing foot whose sole is more than TOUCHDOWN_TOLERANCE above
    the map's ground under its centre (on a step's nose, against a riser: its contact is no
    touchdown; gait_scheduler), else 1 (also without a map).
    With follow_the_leader, the state keeps each front foot's last LEADER_HISTORY
    touchdown points (updated every period from contact and foot_positions).
    """

    def __init__(
        self,
        *,
        robot: Robot,
        params: FootstepPlannerParams,
        terrain_map: bool = False,
        period: float = CONTROL_PERIOD,
    ):
        """terrain_map: the terrain_map input will be connected (perception)."""
        super().__init__()
        self._period = period
        self.set_name("footstep_planner")
        self._params = params
        self._p_BS = robot.p_BS
        self._max_step = params.max_step_fraction * robot.max_leg_reach
        self._height = robot.nominal_base_height
        self._foot_radius = robot.foot_radius
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.command_input = self.DeclareVectorInputPort("command", 3)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        self.swing_progress_input = self.DeclareVectorInputPort("swing_progress", 4)
        self.swing_duration_input = self.DeclareVectorInputPort("swing_duration", 4)
        self.stance_duration_input = self.DeclareVectorInputPort("stance_duration", 4)
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions", 12)
        self.terrain_map_input = self.DeclareAbstractInputPort(
            "terrain_map", AbstractValue.Make(ElevationMap(TerrainMapParams()))
        )

        # State: the front feet's touchdown points, K per front leg (FR then FL), the
        # contact at the last update (to see touchdowns) and each foot's last stance position;
        # updated only when a parameter needs them.
        self._history = LEADER_HISTORY
        self._touchdowns = self.DeclareDiscreteState(np.full(2 * self._history * 3, np.nan))
        self._previous_contact = self.DeclareDiscreteState(np.ones(4))
        self._liftoff_points = self.DeclareDiscreteState(np.zeros(12))
        self._latched_heights = self.DeclareDiscreteState(np.full(4, np.nan))
        # Each swing's foothold at the last update, and whether the leg's last swing ended
        # short of it (blocked).
        self._swing_targets = self.DeclareDiscreteState(np.full(12, np.nan))
        self._blocked = self.DeclareDiscreteState(np.zeros(4))
        if (
            params.follow_the_leader
            or params.foothold_height == "liftoff"
            or terrain_map
            or params.blocked_distance > 0
        ):
            self.DeclareInitializationDiscreteUpdateEvent(self._calc_record)
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._calc_record)
        self.footholds_output = self.DeclareVectorOutputPort(
            "footholds", 12, timed("footstep_planner")(self._calc_footholds)
        )
        self.swing_heights_output = self.DeclareVectorOutputPort(
            "swing_heights", 4, self._calc_swing_heights
        )
        self.swing_lift_fractions_output = self.DeclareVectorOutputPort(
            "swing_lift_fractions", 4, self._calc_swing_lift_fractions
        )
        self.planned_footholds_output = self.DeclareVectorOutputPort(
            "planned_footholds", 12, self._calc_planned_footholds
        )
        self.touchdown_gate_output = self.DeclareVectorOutputPort(
            "touchdown_gate", 4, self._calc_touchdown_gate
        )

    def _calc_record(self, context, state):
        contact = self.contact_input.Eval(context) > 0.5
        before = context.get_discrete_state(self._previous_contact).get_value() > 0.5
        if context.get_time() == 0.0:
            before = np.zeros(4, dtype=bool)  # the initial stance counts as touchdowns
        points = (
            context.get_discrete_state(self._touchdowns)
            .get_value()
            .reshape(2, self._history, 3)
            .copy()
        )
        feet = self.foot_positions_input.Eval(context).reshape(4, 3)
        for leg in (0, 1):
            if contact[leg] and not before[leg]:
                points[leg] = np.roll(points[leg], 1, axis=0)
                points[leg, 0] = feet[leg]
        state.get_mutable_vector(self._touchdowns).SetFromVector(points.reshape(-1))
        liftoff = context.get_discrete_state(self._liftoff_points).get_value().reshape(4, 3)
        state.get_mutable_vector(self._liftoff_points).SetFromVector(
            np.where(contact[:, None], feet, liftoff).reshape(12)
        )
        state.get_mutable_vector(self._previous_contact).SetFromVector(contact.astype(float))
        if self._params.blocked_distance > 0:
            # A swing that touched down short of its foothold met something it could not
            # see (a riser, a block): the leg's next swing rises first, and higher.
            targets = context.get_discrete_state(self._swing_targets).get_value().reshape(4, 3)
            touchdown = contact & ~before & np.isfinite(targets[:, 0])
            short = np.hypot(*(feet[:, :2] - targets[:, :2]).T) > self._params.blocked_distance
            blocked = context.get_discrete_state(self._blocked).get_value() > 0.5
            blocked = np.where(touchdown, short, blocked)
            state.get_mutable_vector(self._blocked).SetFromVector(blocked.astype(float))
            footholds = self.footholds_output.Eval(context).reshape(4, 3)
            state.get_mutable_vector(self._swing_targets).SetFromVector(
                np.where(contact[:, None], np.nan, footholds).reshape(-1)
            )
        if self._terrain(context) is not None:
            # Past LATCH_PROGRESS a swing keeps to its tread: the Raibert point still moves,
            # but the foothold no longer jumps to the next tread and back mid-swing.
            latched = context.get_discrete_state(self._latched_heights).get_value().copy()
            late = (
                (~contact)
                & (self.swing_progress_input.Eval(context) >= LATCH_PROGRESS)
                & np.isnan(latched)
            )
            if late.any():
                latched[late] = self.footholds_output.Eval(context).reshape(4, 3)[late, 2]
            latched[contact] = np.nan
            state.get_mutable_vector(self._latched_heights).SetFromVector(latched)

    def _calc_touchdown_gate(self, context, output: BasicVector):
        gate = np.ones(4)
        terrain = self._terrain(context)
        if terrain is not None:
            feet = self.foot_positions_input.Eval(context).reshape(4, 3)
            ground = terrain.height_at(feet[:, :2])
            above = feet[:, 2] - self._foot_radius - ground
            swing = self.contact_input.Eval(context) < 0.5
            measured = np.isfinite(above) & ~terrain.guessed_at(feet[:, :2])
            gate[swing & measured & (above > TOUCHDOWN_TOLERANCE)] = 0.0
        output.SetFromVector(gate)

    def _calc_planned_footholds(self, context, output: BasicVector):
        footholds, stance, feet = self._planned(context)
        footholds[stance] = feet[stance]
        output.SetFromVector(footholds.reshape(12))

    def _calc_footholds(self, context, output: BasicVector):
        footholds, stance, feet = self._planned(context)
        terrain = self._terrain(context)
        if terrain is not None:
            footholds = adapt_footholds(
                terrain,
                footholds,
                ~stance,
                radius=SEARCH_RADIUS,
                foot_radius=self._foot_radius,
                latched_heights=context.get_discrete_state(self._latched_heights).get_value(),
            )
        footholds[stance] = feet[stance]
        output.SetFromVector(footholds.reshape(12))

    def _planned(self, context):
        """(footholds 4x3 before the map's adaptation, stance, feet): Raibert, the blind
        height policy, follow the leader."""
        base = self.base_state_input.Eval(context)
        yaw = roll_pitch_yaw(base[0:4])[2]
        contact = self.contact_input.Eval(context)
        remaining = (
            1.0 - self.swing_progress_input.Eval(context)
        ) * self.swing_duration_input.Eval(context)
        feet = self.foot_positions_input.Eval(context).reshape(4, 3)
        footholds = raibert_footholds(
            p_BH_shoulders=self._p_BS,
            p_WB=base[4:7],
            yaw=yaw,
            v_WB=base[10:13],
            command=self.command_input.Eval(context),
            swing_remaining=remaining,
            stance_duration=self.stance_duration_input.Eval(context),
            height=self._height,
            params=self._params,
            max_step=self._max_step,
        )
        stance = contact > 0.5
        if self._params.foothold_height == "liftoff":
            footholds[:, 2] = (
                context.get_discrete_state(self._liftoff_points).get_value().reshape(4, 3)[:, 2]
            )
        else:
            footholds[:, 2] = feet[stance, 2].mean() if stance.any() else feet[:, 2].min()
        if self._params.follow_the_leader:
            footholds, _ = self._follow(context, footholds, ~stance)
        return footholds, stance, feet

    def _terrain(self, context):
        """The terrain map, or None (unconnected, or no frame fused yet)."""
        if not self.terrain_map_input.HasValue(context):
            return None
        terrain = self.terrain_map_input.Eval(context)
        return terrain if terrain is not None and terrain.known().any() else None

    def _follow(self, context, footholds, swing):
        points = (
            context.get_discrete_state(self._touchdowns).get_value().reshape(2, self._history, 3)
        )
        return follow_the_leader(
            footholds,
            {hind: points[front] for hind, front in LEADER_OF.items()},
            swing,
            snap_radius=SNAP_RADIUS,
        )

    def _swing_paths(self, context):
        """(terrain, swing legs, their lift-off points, their footholds), or None without a
        map. From the lift-off point, as the whole-body controller's swing curve: from the
        foot's current position, a foot that had risen near a riser's nose no longer saw
        the riser, and its lift fraction dropped to 0 mid-swing (the horizontal reference
        jumped forward at the nose's height)."""
        terrain = self._terrain(context)
        if terrain is None:
            return None
        swing = self.contact_input.Eval(context) < 0.5
        footholds = self.footholds_output.Eval(context).reshape(4, 3)
        liftoff = context.get_discrete_state(self._liftoff_points).get_value().reshape(4, 3)
        return terrain, np.flatnonzero(swing), liftoff[swing], footholds[swing]

    def _blocked_swings(self, context):
        """Per leg: in swing after a swing that ended short of its foothold (blind only:
        with a map the swing's lift and apex come from the mapped heights)."""
        if not self._params.blocked_distance > 0:
            return np.zeros(4, dtype=bool)
        return (context.get_discrete_state(self._blocked).get_value() > 0.5) & (
            self.contact_input.Eval(context) < 0.5
        )

    def _calc_swing_lift_fractions(self, context, output: BasicVector):
        fractions = np.full(4, -1.0)
        paths = self._swing_paths(context)
        if paths is None:
            fractions[self._blocked_swings(context)] = BLOCKED_LIFT_FRACTION
        else:
            terrain, legs, start, end = paths
            distance = riser_distance(terrain, start, end, foot_radius=self._foot_radius)
            near = STEP_LIFT_DISTANCE
            stepping = distance <= near
            # From STEP_LIFT_FRACTION at STEP_LIFT_DISTANCE to step_lift_fraction_at_riser
            # for a foot against the riser (which must be over the nose before it moves).
            closeness = 1.0 - distance[stepping] / max(near, 1e-9)
            fractions[legs[stepping]] = STEP_LIFT_FRACTION + closeness * (
                self._params.step_lift_fraction_at_riser - STEP_LIFT_FRACTION
            )
        output.SetFromVector(fractions)

    def _calc_swing_heights(self, context, output: BasicVector):
        heights = np.full(4, -1.0)
        paths = self._swing_paths(context)
        if paths is not None:
            terrain, legs, start, end = paths
            heights[legs] = path_clearance(
                terrain, start, end, MAP_CLEARANCE, foot_radius=self._foot_radius
            )
            # Into what the map only guesses, the blind swing (the leg controller's height).
            heights[legs[path_guessed(terrain, start, end)]] = -1.0
            output.SetFromVector(heights)
            return
        if self._params.follow_the_leader:
            footholds = self.footholds_output.Eval(context).reshape(4, 3)
            swing = self.contact_input.Eval(context) < 0.5
            _, snapped = self._follow(context, footholds, swing)
            heights[snapped] = KNOWN_FOOTHOLD_CLEARANCE
        heights[self._blocked_swings(context)] = BLOCKED_SWING_HEIGHT
        output.SetFromVector(heights)
