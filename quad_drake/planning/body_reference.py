"""The body's reference for the MPC: the operator's velocity integrated over the horizon.

As in MIT's convex MPC (paper section 3.1: the operator gives vx, vy, wz; the height and the
remaining two angles are the controller's to choose): the commanded velocity (acceleration
limited) is integrated into a desired position and yaw, kept within a bounded distance of
the estimate so a disturbance does not wind it up; the height reference is the nominal body
height above the mean height of the feet, reached from the start crouch along a smooth
rise. The feet's height is the mean of the stance feet, latched while a foot is in stance
(a swing foot's height says nothing about the ground). Roll and pitch references are level.

With `walking_plane` (paper 3.2-3.3) the height and the pitch and roll come instead from the
local walking plane fitted to each leg's last contact point (eq. 6; planning/walking_plane):
the body h* above the plane, parallel to it (eq. 7-8). With `pitch_roll_heuristics` the
velocity heuristics psi~ = k_vx vx_d + k_ox, phi~ = k_vy vy_d + k_oy are added.

The MPC state layout (12): [roll, pitch, yaw, p_WC (3), w_WB in W (3), v_WC in W (3)], with C
the whole-robot centre of mass at the nominal stance (offset p_BC from the base origin).
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.rotations import (
    cross,
    roll_pitch_yaw,
    rotation_from_quaternion,
    rotation_from_roll_pitch_yaw,
)
from quad_drake.common.timing import timed
from quad_drake.planning.global_height import GlobalHeightLine
from quad_drake.planning.pitch_roll_heuristics import PitchRollHeuristics
from quad_drake.planning.walking_plane import (
    fit_walking_plane,
    update_contact_points,
    walking_plane_reference,
)
from quad_drake.robot.model import Robot

MAX_YAW_ACCELERATION = 4.0
"""[rad/s^2] The limit on the commanded yaw rate's change."""

MAX_YAW_ERROR = 0.2
"""[rad] How far the integrated yaw reference may lead the estimate."""


@dataclasses.dataclass
class BodyReferenceParams:
    """max_acceleration [m/s^2]: the limit on the command's (MAX_YAW_ACCELERATION for wz).
    max_position_error [m]: how far the integrated reference may lead the estimate (MIT's
    0.1 m; MAX_YAW_ERROR for the yaw). With the walking plane the height reference is the plane's
    at the reference's position, so on a slope the lead also raises it.
    rise_duration [s]: crouch to nominal height. height_offset [m]: added to the model's
    nominal base height.
    With the walking plane: plane_time_constant [s] low-passes its height, pitch and roll
    references (the plane jumps at every touchdown; the MPC should see a ramp, not a step);
    plane_max_pitch, plane_max_roll [rad] bound its angles. Why a roll bound: in a trot on
    stairs the diagonal pairs stand on different treads, so the four last contacts of a
    level staircase fit a plane rolled by up to atan(rise / stance width) (0.5 rad for the
    A1 on 15 cm steps); a side slope steeper than the bound is not representable blind.
    max_leg_extension (0 = off): the walking plane's height reference is lowered until no
    foot is farther from its shoulder than this fraction of the leg's reach (thigh +
    calf). Why: on stairs a hind foot still on the lower tread is below the plane fitted
    to all four, and at the plane's height its leg is straight at the knee's joint limit,
    where it can neither push nor lift off. Every foot, not only the stance feet: a foot
    reaching for a late contact (paper 3.5) is not in stance, and with the stance feet
    alone the body rose as the hind feet stepped up until that foot could no longer
    reach its tread (at 18 cm a front foot reached for 0.2 s, 0.15 s of it with one hind
    foot carrying the robot); a foot in swing is nearer its shoulder than in stance,
    except at its ends, where it is where a stance foot would be.
    lowest_base_above_feet [m]: that limit never takes the base origin lower than this
    above the highest stance foot's sole (the trunk must stay clear of the tread the front
    feet stand on)."""

    max_acceleration: float = parameter(1.5, greater_than=0.0, unit="m/s^2")
    max_position_error: float = parameter(0.1, minimum=0.0, unit="m")
    rise_duration: float = parameter(0.8, greater_than=0.0, unit="s")
    height_offset: float = parameter(0.0, unit="m")
    plane_time_constant: float = parameter(0.1, minimum=0.0, unit="s")
    plane_max_pitch: float = parameter(0.6, minimum=0.0, less_than=math.pi / 2, unit="rad")
    plane_max_roll: float = parameter(0.1, minimum=0.0, less_than=math.pi / 2, unit="rad")
    max_leg_extension: float = parameter(0.0, minimum=0.0, maximum=1.0)
    lowest_base_above_feet: float = parameter(0.15, minimum=0.0, unit="m")

    def validate(self, prefix: str = "controller.body."):
        validate_fields(self, prefix)


def mpc_state_from_base_state(base_state, p_BC) -> np.ndarray:
    """The MPC's 12-state from the estimator's [quat wxyz, p_WB, w_W, v_W] (13)."""
    offset_W = rotation_from_quaternion(base_state[0:4]) @ p_BC
    w_W = base_state[7:10]
    return np.concatenate(
        [
            roll_pitch_yaw(base_state[0:4]),
            base_state[4:7] + offset_W,
            w_W,
            base_state[10:13] + cross(w_W, offset_W),
        ]
    )


def reach_limited_height(*, p_WB, rpy, p_BS, p_WF, max_length) -> float:
    """The highest base height <= p_WB[2] at which every foot p_WF (N x 3, world) is within
    max_length of its shoulder p_BS (N x 3, body frame), the base at p_WB (3) with attitude
    rpy (roll, pitch, yaw), lowered vertically. A foot farther than max_length horizontally
    gets the height that puts its shoulder level with it."""
    R_WB = rotation_from_roll_pitch_yaw(*rpy)
    p_WS = np.asarray(p_WB, dtype=float) + np.asarray(p_BS, dtype=float) @ R_WB.T
    offset = p_WS - np.asarray(p_WF, dtype=float).reshape(-1, 3)
    horizontal = np.minimum(np.hypot(offset[:, 0], offset[:, 1]), max_length)
    excess = offset[:, 2] - np.sqrt(max_length**2 - horizontal**2)
    return float(p_WB[2] - max(0.0, excess.max(initial=0.0)))


_CONTACT_POINTS = slice(8, 20)
_PLANE_HEIGHT, _PLANE_PITCH, _PLANE_ROLL = 20, 21, 22
_STATE_SIZE = 23


class BodyReference(LeafSystem):
    """The MPC's state and reference trajectory (see module docstring).

    .. pydrake_system::

        name: body_reference
        input_ports:
        - base_state
        - command
        - foot_positions
        - contact
        output_ports:
        - mpc_state
        - reference_trajectory
        - desired_state
        - walking_plane

    mpc_state: x0 (12); reference_trajectory: horizon_steps x 12, row-major, for the MPC
    steps k = 1..horizon_steps at spacing mpc_dt; desired_state: the same reference now
    (12; for the whole-body controller's body tasks); walking_plane: [unit normal n (3),
    offset d] of the plane fitted to each leg's last contact point(s) (n . p = d, world; eq.
    6), for the overlay.
    """

    def __init__(
        self,
        *,
        robot: Robot,
        params: BodyReferenceParams,
        horizon_steps: int,
        mpc_dt: float,
        walking_plane: bool = False,
        heuristics: PitchRollHeuristics = None,
        global_height: GlobalHeightLine = None,
        period: float = CONTROL_PERIOD,
    ):
        """walking_plane: height, pitch and roll from the walking plane (eq. 6-8).
        heuristics: the velocity heuristics' coefficients, or None for none.
        global_height: the known obstacle's ground line (Fig. 4), or None: height and
        pitch from it instead (roll still from the walking plane when that is on)."""
        super().__init__()
        self._period = period
        self.set_name("body_reference")
        self._params = params
        # The height, pitch and roll come from the plane state (filtered) when either the
        # walking plane or the global height line sets them.
        self._plane_reference = walking_plane or global_height is not None
        self._walking_plane = walking_plane
        self._global_height = global_height
        hips_x = robot.p_BH[:, 0]
        self._p_BS = robot.p_BS
        self._max_leg_length = params.max_leg_extension * robot.max_leg_reach
        self._body_length = float(hips_x.max() - hips_x.min())
        self._foot_radius = robot.foot_radius
        self._heuristics = heuristics
        self._horizon = horizon_steps
        self._mpc_dt = mpc_dt
        self._p_BC = robot.p_BCom_nominal
        self._leg_height = robot.nominal_base_height - robot.foot_radius + params.height_offset
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.command_input = self.DeclareVectorInputPort("command", 3)
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions", 12)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        # State: desired p_WC xy (2), yaw (1), filtered command (3), start COM height (1),
        # stance feet height (1), each leg's last contact point in W (12), and the walking
        # plane's COM height, pitch and roll references (3).
        self._desired = self.DeclareDiscreteState(_STATE_SIZE)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            self._period, 0.0, timed("body_reference")(self._calc_update)
        )
        self.mpc_state_output = self.DeclareVectorOutputPort("mpc_state", 12, self._calc_mpc_state)
        self.reference_trajectory_output = self.DeclareVectorOutputPort(
            "reference_trajectory",
            horizon_steps * 12,
            self._calc_reference,
            prerequisites_of_calc={self.discrete_state_ticket(self._desired), self.time_ticket()},
        )
        self.desired_state_output = self.DeclareVectorOutputPort(
            "desired_state",
            12,
            self._calc_desired_state,
            prerequisites_of_calc={self.discrete_state_ticket(self._desired), self.time_ticket()},
        )
        self.walking_plane_output = self.DeclareVectorOutputPort(
            "walking_plane",
            4,
            self._calc_walking_plane,
            prerequisites_of_calc={self.discrete_state_ticket(self._desired)},
        )

    def _calc_initialize(self, context, state):
        x0 = mpc_state_from_base_state(self.base_state_input.Eval(context), self._p_BC)
        feet = self.foot_positions_input.Eval(context).reshape(4, 3)
        target = feet[:, 2].mean() + self._leg_height + self._p_BC[2]
        state.get_mutable_vector(self._desired).SetFromVector(
            np.concatenate(
                [
                    x0[3:5],
                    [x0[2]],
                    np.zeros(3),
                    [x0[5]],
                    [feet[:, 2].mean()],
                    feet.reshape(12),
                    [target, 0.0, 0.0],
                ]
            )
        )

    def _calc_update(self, context, state):
        params = self._params
        dt = self._period
        desired = context.get_discrete_state(self._desired).get_value().copy()
        x0 = mpc_state_from_base_state(self.base_state_input.Eval(context), self._p_BC)
        command = self.command_input.Eval(context)
        filtered = desired[3:6]
        limits = (
            np.array([params.max_acceleration, params.max_acceleration, MAX_YAW_ACCELERATION]) * dt
        )
        filtered = filtered + np.minimum(np.maximum(command - filtered, -limits), limits)
        yaw = desired[2] + filtered[2] * dt
        c, s = math.cos(yaw), math.sin(yaw)
        xy = desired[0:2] + dt * np.array(
            [c * filtered[0] - s * filtered[1], s * filtered[0] + c * filtered[1]]
        )
        error = xy - x0[3:5]
        distance = np.linalg.norm(error)
        if distance > params.max_position_error:
            xy = x0[3:5] + error * params.max_position_error / distance
        yaw_error = math.remainder(yaw - x0[2], 2 * math.pi)
        yaw = x0[2] + min(max(yaw_error, -MAX_YAW_ERROR), MAX_YAW_ERROR)
        stance = self.contact_input.Eval(context) > 0.5
        feet_height = desired[7]
        feet = self.foot_positions_input.Eval(context).reshape(4, 3)
        if stance.any():
            feet_height = feet[stance, 2].mean()
        points = update_contact_points(desired[_CONTACT_POINTS].reshape(4, 3), feet, stance)
        plane = desired[_PLANE_HEIGHT:_STATE_SIZE]
        if self._plane_reference:
            target = np.array([feet_height + self._leg_height + self._p_BC[2], 0.0, 0.0])
            if self._walking_plane:
                reference = walking_plane_reference(points, xy, yaw, self._leg_height)
                target = np.array(
                    [
                        reference.height + self._p_BC[2],
                        min(max(reference.pitch, -params.plane_max_pitch), params.plane_max_pitch),
                        min(max(reference.roll, -params.plane_max_roll), params.plane_max_roll),
                    ]
                )
                if self._max_leg_length > 0 and stance.any():
                    rpy = (target[2], target[1], yaw)
                    p_BC_W = rotation_from_roll_pitch_yaw(*rpy) @ self._p_BC
                    p_WB = np.array([*xy, target[0]]) - p_BC_W
                    lowest = (
                        feet[stance, 2].max() - self._foot_radius + params.lowest_base_above_feet
                    )
                    height = reach_limited_height(
                        p_WB=p_WB,
                        rpy=rpy,
                        p_BS=self._p_BS,
                        p_WF=feet,
                        max_length=self._max_leg_length,
                    )
                    target[0] = min(p_WB[2], max(height, lowest)) + p_BC_W[2]
            if self._global_height is not None:
                # The line is the ground; the plane runs through the foot centres.
                z, pitch = self._global_height.reference(
                    xy, self._leg_height + self._foot_radius, self._body_length
                )
                target[0:2] = z + self._p_BC[2], pitch
            blend = (
                1.0
                if params.plane_time_constant == 0
                else min(1.0, dt / params.plane_time_constant)
            )
            plane = plane + blend * (target - plane)
        state.get_mutable_vector(self._desired).SetFromVector(
            np.concatenate(
                [xy, [yaw], filtered, desired[6:7], [feet_height], points.reshape(12), plane]
            )
        )

    def _calc_walking_plane(self, context, output: BasicVector):
        points = context.get_discrete_state(self._desired).get_value()[_CONTACT_POINTS]
        fit = fit_walking_plane(points.reshape(4, 3))
        output.SetFromVector(np.concatenate([fit.normal, [fit.offset]]))

    def _calc_mpc_state(self, context, output: BasicVector):
        output.SetFromVector(
            mpc_state_from_base_state(self.base_state_input.Eval(context), self._p_BC)
        )

    def _height_reference(self, context, desired) -> float:
        if self._plane_reference:
            target = desired[_PLANE_HEIGHT]
        else:
            target = desired[7] + self._leg_height + self._p_BC[2]
        s = min(context.get_time() / self._params.rise_duration, 1.0)
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        return desired[6] + blend * (target - desired[6])

    def _calc_reference(self, context, output: BasicVector):
        output.SetFromVector(
            self._rows(context, self._mpc_dt * np.arange(1, self._horizon + 1)).reshape(-1)
        )

    def _calc_desired_state(self, context, output: BasicVector):
        output.SetFromVector(self._rows(context, np.zeros(1))[0])

    def _rows(self, context, elapsed) -> np.ndarray:
        """Reference states (len(elapsed) x 12) at the given times from now."""
        desired = context.get_discrete_state(self._desired).get_value()
        xy, yaw, filtered = desired[0:2], desired[2], desired[3:6]
        height = self._height_reference(context, desired)
        yaw_k = yaw + filtered[2] * elapsed
        c, s = np.cos(yaw_k), np.sin(yaw_k)
        rows = np.zeros((len(elapsed), 12))
        if self._plane_reference:
            rows[:, 0] = desired[_PLANE_ROLL]
            rows[:, 1] = desired[_PLANE_PITCH]
        if self._heuristics is not None:
            offsets = self._heuristics.offsets(filtered[0:2])
            rows[:, 0] += offsets.roll
            rows[:, 1] += offsets.pitch
        rows[:, 2] = yaw_k
        rows[:, 9] = c * filtered[0] - s * filtered[1]
        rows[:, 10] = s * filtered[0] + c * filtered[1]
        rows[:, 3:5] = xy + rows[:, 9:11] * elapsed[:, None]
        rows[:, 5] = height
        rows[:, 8] = filtered[2]
        return rows
