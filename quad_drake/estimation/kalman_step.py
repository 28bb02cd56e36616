"""One step of the linear Kalman filter (paper section 3.2) as compiled pure functions of
arrays.

LinearKalmanFilter (linear_kalman_filter.py, whose docstring gives the model) keeps the
filter's state in its Context as one vector (FILTER_STATE_SIZE), evaluates its inputs and
hands them to `estimator_update`: the input checks, the attitude and the leg kinematics,
then `filter_step`: the prediction with the IMU's acceleration and the rolling feet, and the
correction with the 28 kinematic measurements. `make_model` builds the constant matrices of
that step from the parameters and the period; nothing here modifies its arguments.
"""

import dataclasses

import numpy as np

from quad_drake.common.compiled import kernel
from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.common.small_linalg import (
    cholesky,
    cholesky_solve,
    matmul,
    matmul_at,
    matmul_bt,
    matvec,
    matvec_t,
)
from quad_drake.robot.leg_kinematics import leg_kinematics

GRAVITY = 9.81
NUM_LEGS = 4
STATE_SIZE = 18
MEASUREMENT_SIZE = 28

HIGH_SUSPICION_FACTOR = 1000.0
"""Variance multiplier (1 + (1 - trust) factor) of an untrusted leg's velocity and height
measurements and of its foot's process noise (in swing the foot is free, its measurements
effectively ignored; the Cheetah's)."""

INPUT_SIZE = 47
"""filter_step's inputs: R_WB (9, row-major), accel (3), gyro (3), q, dq (12), contact,
progress (4)."""


@dataclasses.dataclass(frozen=True, eq=False)
class KalmanModel:
    """The constants of one filter step (make_model builds them).

    period [s]: the step dt. A (18 x 18), B (18 x 3): the prediction x <- A x + B a_W.
    H (28 x 18): the measurement matrix. Q_base (6): process noise variances of p_WB and
    v_WB; Q_foot: of a trusted foot's position (times the suspicion of an untrusted one).
    R_position, R_velocity, R_height: measurement variances. trust_window:
    LinearKalmanFilterParams'. foot_radius [m], rolling_feet: a planted foot rolls (module
    docstring of linear_kalman_filter.py) or, rolling_feet false, is still."""

    period: float
    A: np.ndarray
    B: np.ndarray
    H: np.ndarray
    Q_base: np.ndarray
    Q_foot: float
    R_position: float
    R_velocity: float
    R_height: float
    trust_window: float
    foot_radius: float
    rolling_feet: bool

    @property
    def constants(self) -> np.ndarray:
        """The scalars as filter_step takes them: [period, Q_foot, R_position, R_velocity,
        R_height, trust_window, foot_radius, rolling_feet (0/1)]."""
        return np.array(
            [
                self.period,
                self.Q_foot,
                self.R_position,
                self.R_velocity,
                self.R_height,
                self.trust_window,
                self.foot_radius,
                float(self.rolling_feet),
            ]
        )


def make_model(params, period: float, *, foot_radius: float, rolling_feet: bool) -> KalmanModel:
    """params: the filter's LinearKalmanFilterParams; period: its update period [s]."""
    dt = period
    A = np.eye(STATE_SIZE)
    A[0:3, 3:6] = dt * np.eye(3)
    B = np.zeros((STATE_SIZE, 3))
    B[0:3] = 0.5 * dt * dt * np.eye(3)
    B[3:6] = dt * np.eye(3)
    H = np.zeros((MEASUREMENT_SIZE, STATE_SIZE))
    for leg in range(NUM_LEGS):
        rows = slice(3 * leg, 3 * leg + 3)
        H[rows, 0:3] = -np.eye(3)
        H[rows, 6 + 3 * leg : 9 + 3 * leg] = np.eye(3)
        H[12 + 3 * leg : 15 + 3 * leg, 3:6] = np.eye(3)
        H[24 + leg, 6 + 3 * leg + 2] = 1.0
    Q_base = np.concatenate(
        [
            np.full(3, params.process_noise_position**2 * dt),
            np.full(3, params.process_noise_velocity**2 * dt),
        ]
    )
    return KalmanModel(
        period=period,
        A=A,
        B=B,
        H=H,
        Q_base=Q_base,
        Q_foot=params.process_noise_foot**2 * dt,
        R_position=params.measurement_noise_kinematic_position**2,
        R_velocity=params.measurement_noise_kinematic_velocity**2,
        R_height=params.measurement_noise_foot_height**2,
        trust_window=params.trust_window,
        foot_radius=foot_radius,
        rolling_feet=rolling_feet,
    )


@kernel
def filter_step(A, B, H, Q_base, constants, x, P, heights, previous_contact, inputs, p_BF, J):
    """One predict + correct: (ok, x, P, touchdown heights, contact as 0/1), ok false when
    the result is not finite.

    A, B, H, Q_base: KalmanModel's; constants: KalmanModel.constants. x (18), P (18 x 18):
    the estimate and its covariance after the last step. heights (4): each foot's
    touchdown height; previous_contact (4, 0/1): the last step's contact. inputs
    (INPUT_SIZE): the filter's inputs at this step, R_WB (3 x 3 row-major), accel (3),
    gyro (3), q, dq (12), contact, progress (4). p_BF (4 x 3), J (4 x 3 x 3): each foot's
    position in B and its leg's Jacobian at q."""
    period, Q_foot, R_position, R_velocity, R_height = constants[0:5]
    trust_window, foot_radius, rolling_feet = constants[5], constants[6], constants[7]
    R_WB = inputs[0:9].copy().reshape(3, 3)
    accel, gyro = inputs[9:12], inputs[12:15]
    q, dq = inputs[15:27], inputs[27:39]
    contact, progress = inputs[39:43], inputs[43:47]
    heights = heights.copy()

    # Predict (a trusted foot rolls, the others are held still: their own kinematics
    # moves them).
    a_W = matvec(R_WB, accel)
    a_W[2] -= GRAVITY
    x = matvec(A, x) + matvec(B, a_W)
    trust = np.zeros(NUM_LEGS)
    for leg in range(NUM_LEGS):
        if contact[leg] >= 0.5:
            s = min(max(progress[leg], 0.0), 1.0)
            trust[leg] = min(min(s, 1.0 - s) / trust_window, 1.0) if trust_window > 0 else 1.0
    # v_roll (W) of each foot's centre if it rolls on a level surface: w_calf x r z_W,
    # w_calf = w_B + qdot_hip x_B + (qdot_thigh + qdot_calf) R_x(q_hip) y_B.
    v_roll_W = np.zeros((NUM_LEGS, 3))
    if rolling_feet > 0.5:
        for leg in range(NUM_LEGS):
            pitch_rate = dq[3 * leg + 1] + dq[3 * leg + 2]
            w_B = gyro.copy()
            w_B[0] += dq[3 * leg]
            w_B[1] += pitch_rate * np.cos(q[3 * leg])
            w_B[2] += pitch_rate * np.sin(q[3 * leg])
            w_W = matvec(R_WB, w_B)
            v_roll_W[leg, 0] = foot_radius * w_W[1]
            v_roll_W[leg, 1] = -foot_radius * w_W[0]
    suspicion = 1.0 + (1.0 - trust) * HIGH_SUSPICION_FACTOR
    for leg in range(NUM_LEGS):
        for k in range(3):
            x[6 + 3 * leg + k] += trust[leg] * v_roll_W[leg, k] * period
    P = matmul_bt(matmul(A, P), A)
    for i in range(6):
        P[i, i] += Q_base[i]
    for i in range(6, STATE_SIZE):
        P[i, i] += Q_foot * suspicion[(i - 6) // 3]

    # Measurements: each foot relative to the base (W), the base velocity a planted foot
    # implies, and each foot's height.
    y = np.empty(MEASUREMENT_SIZE)
    R = np.empty(MEASUREMENT_SIZE)
    contact_now = np.zeros(NUM_LEGS)
    for leg in range(NUM_LEGS):
        p = p_BF[leg]
        v_rel_B = matvec(J[leg], dq[3 * leg : 3 * leg + 3])
        v_rel_B[0] += gyro[1] * p[2] - gyro[2] * p[1]
        v_rel_B[1] += gyro[2] * p[0] - gyro[0] * p[2]
        v_rel_B[2] += gyro[0] * p[1] - gyro[1] * p[0]
        p_rel_W = matvec(R_WB, p)
        v_base_W = v_roll_W[leg] - matvec(R_WB, v_rel_B)
        # A foot touching down latches its height, from the kinematics and the predicted
        # base height, and keeps re-latching it while it settles (the trust window): a
        # foot that sinks or slides into place after the contact flag rose would otherwise
        # leave its first, too high, reading latched, and every step would add that to
        # the height.
        if contact[leg] >= 0.5:
            contact_now[leg] = 1.0
            if previous_contact[leg] < 0.5 or progress[leg] < trust_window:
                heights[leg] = x[2] + p_rel_W[2]
        weight = trust[leg]
        for k in range(3):
            y[3 * leg + k] = p_rel_W[k]
            y[12 + 3 * leg + k] = (1.0 - weight) * x[3 + k] + weight * v_base_W[k]
            R[3 * leg + k] = R_position
            R[12 + 3 * leg + k] = R_velocity * suspicion[leg]
        y[24 + leg] = (1.0 - weight) * x[8 + 3 * leg] + weight * heights[leg]
        R[24 + leg] = R_height * suspicion[leg]

    # Correct: K = (S^-1 H P)^T, S = H P H^T + R symmetric positive definite.
    HP = matmul(H, P)
    S = matmul_bt(HP, H)
    for i in range(MEASUREMENT_SIZE):
        S[i, i] += R[i]
    factored, L = cholesky(S)
    if not factored:
        return False, x, P, heights, np.zeros(NUM_LEGS)
    K_T = cholesky_solve(L, HP)
    x = x + matvec_t(K_T, y - matvec(H, x))
    P = P - matmul_at(K_T, HP)
    P = 0.5 * (P + P.T)
    ok = np.all(np.isfinite(x)) and np.all(np.isfinite(P))
    return ok, x, P, heights, contact_now


FILTER_STATE_SIZE = 358
"""The filter's state as one vector (estimator_update): x (18), P (324, row-major), the
touchdown heights (4), the last step's contact (4, 0/1), the IMU's attitude quaternion wxyz
and w_WB in W at the last step (7), and initialised (1, 0/1); each part ends at the index
below."""

X_END, COVARIANCE_END, HEIGHTS_END, CONTACT_END, QUATERNION_END = 18, 342, 346, 350, 354
ATTITUDE_END = INITIALIZED = 357


@kernel
def estimator_update(
    A,
    B,
    H,
    Q_base,
    constants,
    leg_geometry,
    state,
    quaternion,
    gyro,
    accel,
    q,
    dq,
    contact,
    progress,
):
    """(updated, next state): one filter step from the filter's state (FILTER_STATE_SIZE) and
    its inputs (LinearKalmanFilter's ports); updated false, and the state returned as it
    was, when an input is not finite, the quaternion is zero or the result is not finite.
    leg_geometry: Robot.leg_geometry."""
    finite = (
        np.all(np.isfinite(quaternion))
        and np.all(np.isfinite(gyro))
        and np.all(np.isfinite(accel))
        and np.all(np.isfinite(q))
        and np.all(np.isfinite(dq))
        and np.all(np.isfinite(contact))
        and np.all(np.isfinite(progress))
    )
    norm = np.sqrt(np.sum(quaternion**2)) if finite else 0.0
    if norm < 1e-3:
        return False, state
    unit = quaternion / norm
    inputs = np.empty(INPUT_SIZE)
    inputs[0:9] = rotation_from_quaternion(unit).reshape(9)
    inputs[9:12] = accel
    inputs[12:15] = gyro
    inputs[15:27] = q
    inputs[27:39] = dq
    inputs[39:43] = contact
    inputs[43:47] = progress
    p_BF, J = leg_kinematics(q, leg_geometry[0], leg_geometry[1], leg_geometry[2], leg_geometry[3])
    P = state[X_END:COVARIANCE_END].copy().reshape(STATE_SIZE, STATE_SIZE)
    heights, previous_contact = state[COVARIANCE_END:HEIGHTS_END], state[HEIGHTS_END:CONTACT_END]
    ok, x, P, heights, contact_now = filter_step(
        A, B, H, Q_base, constants, state[0:X_END], P, heights, previous_contact, inputs, p_BF, J
    )
    if not ok:
        return False, state
    next_state = state.copy()
    next_state[0:X_END] = x
    next_state[X_END:COVARIANCE_END] = P.reshape(-1)
    next_state[COVARIANCE_END:HEIGHTS_END] = heights
    next_state[HEIGHTS_END:CONTACT_END] = contact_now
    next_state[CONTACT_END:QUATERNION_END] = unit
    next_state[QUATERNION_END:ATTITUDE_END] = matvec(inputs[0:9].copy().reshape(3, 3), gyro)
    return True, next_state
