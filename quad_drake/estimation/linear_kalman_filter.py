"""Linear Kalman filter fusing leg kinematics and the IMU (paper section 3.2).

The paper localises the body with "an observer based on the Kalman filter (Bloesch et al.
2013)"; this is the linear form of that filter used on the MIT Cheetah robots
(LinearKFPositionVelocityEstimator): the IMU's orientation is taken as given, and a linear
filter estimates

    x = [p_WB (3), v_WB (3, in W), p_WF for FR, FL, RR, RL (12, in W)]      (18)

with process model (period dt, a_W = R_WB a_imu + g_W, g_W = [0, 0, -9.81])

    p_WB += v_WB dt + a_W dt^2 / 2,   v_WB += a_W dt,   p_WF += v_roll,F dt,

and 28 measurements per tick:

    p_WF,i - p_WB = R_WB p_BF,i(q)                                          (12, every leg)
    v_WB          = v_roll,i - R_WB (J_i(q) dq + w_B x p_BF,i)              (12, stance legs)
    p_WF,i z      = its height at touchdown                                  (4, stance legs)

The second is the base velocity implied by a planted foot; the third holds a stance foot's
height.

A planted foot is a sphere (radius r, from the model) that rolls as its calf turns: its
centre moves at v_roll = w_calf,W x (r z_W) (the Cheetah takes it as still: the constructor's
rolling_feet false). Ignoring it, the A1's estimate fell 4 cm behind the true base within 1.5 s of
trotting (the centre moves r times the calf's swing angle, about 1 cm, every stance), which
an elevation map fused through the estimate smears across treads.

The Cheetah measures a stance foot's height as 0 (flat ground); on stairs the ground is not
flat, so when a foot's contact flag rises its height is latched from the
kinematics and the predicted base height (p_WB z + (R_WB p_BF) z), re-latched while the
foot settles (stance progress below trust_window, while its trust is still ramping up) and
then held for the stance. (Latching only at the flag's rise made the height drift by the
foot's settling on every step: 13 cm in 8 s of stepping in place on balance_step; with
the settling window, 0.6 cm rms.)
That keeps the feet, and hence the base, from drifting vertically while a foot is planted;
across steps the height is relative (each touchdown inherits the estimate's error at that
instant), as any leg-odometry height without a terrain map.

Each leg's "trust" ramps with its stance progress s (as the Cheetah's):
trust = min(s / w, 1, (1 - s) / w) in stance (w = trust_window), 0 in swing. An untrusted
leg's velocity and height measurements are replaced by the filter's own prediction, and
their variances and the foot's process noise are multiplied by
(1 + (1 - trust) kalman_step.HIGH_SUSPICION_FACTOR), so a swing foot follows the kinematics
freely (its position measurement, kept at full weight as on the Cheetah, moves the foot,
not the base) and is pinned again after touchdown.

The filter step itself (predict, correct, trust, the rolling feet, the model matrices) is
pure functions of arrays in kalman_step.py; this system keeps the state and reads the inputs.

Everything stays in the Context's discrete state; the outputs are views of it (they do not
depend on the inputs, so they are not recomputed at every plant step).
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.common.timing import timed
from quad_drake.estimation import kalman_step
from quad_drake.estimation.kalman_step import NUM_LEGS, STATE_SIZE, estimator_update, make_model
from quad_drake.robot.leg_kinematics import foot_positions_in_base
from quad_drake.robot.model import Robot

BASE_STATE_SIZE = 13
"""base_state layout: quaternion wxyz (4), p_WB (3), w_WB in W (3), v_WB in W (3), i.e.
Drake's floating-base q followed by its v."""

INITIAL_POSITION_STD = 0.01
"""[m] Initial standard deviation of the base and feet positions."""

INITIAL_VELOCITY_STD = 0.1
"""[m/s] Initial standard deviation of the base velocity (the robot starts at rest)."""


@dataclasses.dataclass
class LinearKalmanFilterParams:
    """Noise, trust and start-up parameters of the linear Kalman filter.

    The noise defaults are the MIT Cheetah's tuning (LinearKFPositionVelocityEstimator,
    given there as variances scaled by dt) rewritten as standard deviations; the suspicion
    factor is 10x the Cheetah's 100: with touchdown-latched (not absolute) foot heights a
    lagging swing foot would otherwise leak into the base height step after step (measured
    on the synthetic trot of the tests: about 0.25 cm/s of height drift at 100, under
    0.05 cm/s at 1000).

    process_noise_position [m/sqrt(s)]: random walk of p_WB beyond v dt (Q = sigma^2 dt).
    process_noise_velocity [m/s/sqrt(s)]: accelerometer noise and bias, and gravity leaking
        through orientation error (Q = sigma^2 dt).
    process_noise_foot [m/sqrt(s)]: slip of a planted foot (Q = sigma^2 dt; multiplied for
        swing feet, see kalman_step.HIGH_SUSPICION_FACTOR).
    measurement_noise_kinematic_position [m]: per-sample error of R_WB p_BF(q) (joint
        offsets, link lengths, foot rolling).
    measurement_noise_kinematic_velocity [m/s]: per-sample error of the base velocity
        implied by a planted foot (joint-rate noise, foot rolling, impacts).
    measurement_noise_foot_height [m]: how firmly a stance foot holds its touchdown height.
    trust_window [-]: stance-progress fraction over which trust ramps up after touchdown and
        down before lift-off; 0 trusts every stance leg fully.
    """

    process_noise_position: float = parameter(0.03, greater_than=0.0, unit="m/sqrt(s)")
    process_noise_velocity: float = parameter(0.1, greater_than=0.0, unit="m/s/sqrt(s)")
    process_noise_foot: float = parameter(0.045, greater_than=0.0, unit="m/sqrt(s)")
    measurement_noise_kinematic_position: float = parameter(0.03, greater_than=0.0, unit="m")
    measurement_noise_kinematic_velocity: float = parameter(0.3, greater_than=0.0, unit="m/s")
    measurement_noise_foot_height: float = parameter(0.03, greater_than=0.0, unit="m")
    trust_window: float = parameter(0.2, minimum=0.0, maximum=0.5)

    def validate(self, prefix: str = "controller.kalman."):
        validate_fields(self, prefix)


@dataclasses.dataclass
class StartOnMap:
    """Where the robot starts, as a real robot is told its start pose on the map: the base
    origin's x, y [m] in W, and the terrain height [m] under its lowest foot (the base's
    initial height follows from the leg kinematics with that foot's sphere resting on it)."""

    x: float = 0.0
    y: float = 0.0
    ground_height: float = 0.0


class LinearKalmanFilter(LeafSystem):
    """Base position and velocity from leg kinematics and the IMU (see module docstring).

    .. pydrake_system::

        name: state_estimator
        input_ports:
        - imu_orientation
        - imu_angular_velocity
        - imu_acceleration
        - joint_positions
        - joint_velocities
        - contact
        - stance_progress
        output_ports:
        - base_state
        - foot_positions
        - covariance_diagonal

    Inputs: imu_orientation (4): quaternion wxyz of the base B in W (the IMU's attitude
    estimate; B is the floating base, welded to the trunk). imu_angular_velocity (3): gyro,
    w_WB in B. imu_acceleration (3): accelerometer specific force in B at the base origin,
    a_WB - g (reads [0, 0, +9.81] at rest, level). joint_positions, joint_velocities (12,
    project order FR, FL, RR, RL; hip, thigh, calf). contact (4, FR, FL, RR, RL): 1 for a
    stance leg, 0 for swing (planned or detected; >= 0.5 is stance). stance_progress (4): 0
    at touchdown to 1 at lift-off, for stance legs (ignored in swing); a robot standing
    still should report a value away from 0 and 1 (e.g. 0.5), else its legs are not
    trusted.

    Outputs (updated every `period`, from the discrete state): base_state (13): quaternion
    wxyz, p_WB, w_WB in W (= R_WB gyro), v_WB in W. foot_positions (12): p_WF of the foot
    sphere centres, FR, FL, RR, RL, xyz each. covariance_diagonal (18): the diagonal of the
    filter's covariance, in the order of x above.

    An update whose inputs contain a NaN (or a zero quaternion), or whose result would not
    be finite, is skipped: the state is kept. The filter initialises at t = 0 from the
    first measurements (or at the first update with valid inputs), then updates at
    t = k period, k >= 1, each update fusing the inputs at that instant.
    """

    def __init__(
        self,
        *,
        robot: Robot,
        params: LinearKalmanFilterParams,
        start: StartOnMap | None = None,
        rolling_feet: bool = True,
        period: float = CONTROL_PERIOD,
    ):
        """start: where the robot starts (default: the origin on ground at 0 m);
        rolling_feet: planted feet roll (module docstring; false: still, the Cheetah's)."""
        super().__init__()
        self._start = StartOnMap() if start is None else start
        params.validate()
        self.set_name("state_estimator")
        self._robot = robot
        dt = period

        self.imu_orientation_input = self.DeclareVectorInputPort("imu_orientation", 4)
        self.imu_angular_velocity_input = self.DeclareVectorInputPort("imu_angular_velocity", 3)
        self.imu_acceleration_input = self.DeclareVectorInputPort("imu_acceleration", 3)
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", 12)
        self.joint_velocities_input = self.DeclareVectorInputPort("joint_velocities", 12)
        self.contact_input = self.DeclareVectorInputPort("contact", NUM_LEGS)
        self.stance_progress_input = self.DeclareVectorInputPort("stance_progress", NUM_LEGS)

        # The constants of the filter step (kalman_step.py).
        self._model = make_model(
            params, dt, foot_radius=robot.foot_radius, rolling_feet=rolling_feet
        )

        self._kernel_constants = (
            self._model.A,
            self._model.B,
            self._model.H,
            self._model.Q_base,
            self._model.constants,
            robot.leg_geometry,
        )

        # Discrete state, one vector (kalman_step.FILTER_STATE_SIZE; default: nominal
        # stance at the initial position, before the first measurement arrives).
        default_x, default_P = self._initial_estimate(np.eye(3), robot.nominal_joint_positions)
        self._state = self.DeclareDiscreteState(
            self._state_vector(default_x, default_P, np.zeros(NUM_LEGS), [1.0, 0, 0, 0], [0, 0, 0])
        )

        self.DeclareInitializationDiscreteUpdateEvent(self._calc_initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(dt, dt, timed("state_estimator")(self._calc_update))

        self.base_state_output = self.DeclareVectorOutputPort(
            "base_state",
            BASE_STATE_SIZE,
            self._calc_base_state,
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.foot_positions_output = self.DeclareVectorOutputPort(
            "foot_positions",
            3 * NUM_LEGS,
            self._calc_foot_positions,
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.covariance_diagonal_output = self.DeclareVectorOutputPort(
            "covariance_diagonal",
            STATE_SIZE,
            self._calc_covariance_diagonal,
            prerequisites_of_calc={self.xd_ticket()},
        )

    # ----- events ---------------------------------------------------------------------------

    def _inputs(self, context):
        """The seven inputs (quaternion, gyro, accel, q, dq, contact, progress)."""
        return (
            self.imu_orientation_input.Eval(context),
            self.imu_angular_velocity_input.Eval(context),
            self.imu_acceleration_input.Eval(context),
            self.joint_positions_input.Eval(context),
            self.joint_velocities_input.Eval(context),
            self.contact_input.Eval(context),
            self.stance_progress_input.Eval(context),
        )

    def _calc_initialize(self, context, discrete_state):
        quaternion, gyro, _, q, _, contact, _ = inputs = self._inputs(context)
        norm = np.linalg.norm(quaternion)
        if not (np.isfinite(np.concatenate(inputs)).all() and norm >= 1e-3):
            return EventStatus.DidNothing()
        R_WB = rotation_from_quaternion(quaternion)
        x, P = self._initial_estimate(R_WB, q)
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            self._state_vector(x, P, contact >= 0.5, quaternion / norm, R_WB @ gyro, 1.0)
        )
        return EventStatus.Succeeded()

    @staticmethod
    def _state_vector(x, P, contact, quaternion, w_WB_W, initialized=0.0) -> np.ndarray:
        return np.concatenate(
            [x, P.reshape(-1), x[8::3], contact, quaternion, w_WB_W, [initialized]]
        ).astype(float)

    def _initial_estimate(self, R_WB, joint_positions):
        """(x, P): the base at the start's x, y with the lowest foot on the ground, at rest."""
        p_rel_W = foot_positions_in_base(self._robot, joint_positions) @ R_WB.T
        start = self._start
        base_z = start.ground_height + self._robot.foot_radius - float(p_rel_W[:, 2].min())
        p_WB = np.array([start.x, start.y, base_z])
        x = np.concatenate([p_WB, np.zeros(3), (p_WB + p_rel_W).reshape(-1)])
        P = np.diag(
            np.concatenate(
                [
                    np.full(3, INITIAL_POSITION_STD**2),
                    np.full(3, INITIAL_VELOCITY_STD**2),
                    np.full(3 * NUM_LEGS, INITIAL_POSITION_STD**2),
                ]
            )
        )
        return x, P

    def _calc_update(self, context, discrete_state):
        state = context.get_discrete_state(self._state).get_value()
        if state[kalman_step.INITIALIZED] < 0.5:
            return self._calc_initialize(context, discrete_state)
        updated, next_state = estimator_update(
            *self._kernel_constants, state, *self._inputs(context)
        )
        if not updated:
            return EventStatus.DidNothing()
        discrete_state.get_mutable_vector(self._state).SetFromVector(next_state)
        return EventStatus.Succeeded()

    # ----- outputs --------------------------------------------------------------------------

    def _calc_base_state(self, context, output: BasicVector):
        state = context.get_discrete_state(self._state).get_value()
        output.SetFromVector(
            np.concatenate(
                [
                    state[kalman_step.CONTACT_END : kalman_step.QUATERNION_END],
                    state[0:3],
                    state[kalman_step.QUATERNION_END : kalman_step.ATTITUDE_END],
                    state[3:6],
                ]
            )
        )

    def _calc_foot_positions(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[6:18])

    def _calc_covariance_diagonal(self, context, output: BasicVector):
        covariance = context.get_discrete_state(self._state).get_value()[
            kalman_step.X_END : kalman_step.COVARIANCE_END
        ]
        output.SetFromVector(covariance[:: STATE_SIZE + 1])
