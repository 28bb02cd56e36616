"""One step of the linear Kalman filter (paper section 3.2) as pure functions of arrays.

LinearKalmanFilter (linear_kalman_filter.py, whose docstring gives the model) keeps the
filter's state in its Context, evaluates its inputs and the leg kinematics, and hands them
to `filter_step`: the prediction with the IMU's acceleration and the rolling feet, then the
correction with the 28 kinematic measurements. `make_model` builds the constant matrices
of that step from the parameters and the period; nothing here modifies its arguments.
"""

import dataclasses

import numpy as np

from quad_drake.common.rotations import cross_rows

GRAVITY = 9.81
NUM_LEGS = 4
STATE_SIZE = 18
MEASUREMENT_SIZE = 28

HIGH_SUSPICION_FACTOR = 1000.0
"""Variance multiplier (1 + (1 - trust) factor) of an untrusted leg's velocity and height
measurements and of its foot's process noise (in swing the foot is free, its measurements
effectively ignored; the Cheetah's)."""

_GRAVITY_W = np.array([0.0, 0.0, -GRAVITY])
_DIAGONAL = np.diag_indices(STATE_SIZE)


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


def stance_trust(contact, stance_progress, trust_window: float) -> np.ndarray:
    """Per-leg trust in [0, 1]: 0 in swing, ramping in and out over trust_window of stance."""
    stance = np.asarray(contact, dtype=float) >= 0.5
    progress = np.clip(np.asarray(stance_progress, dtype=float), 0.0, 1.0)
    if trust_window > 0:
        ramp = np.minimum(np.minimum(progress, 1.0 - progress) / trust_window, 1.0)
    else:
        ramp = np.ones(NUM_LEGS)
    return np.where(stance, ramp, 0.0)


def rolling_velocity(R_WB, q, dq, gyro, foot_radius: float) -> np.ndarray:
    """v_roll (4x3, W) of each foot's centre if it rolls on a level surface: w_calf x r z_W,
    w_calf = w_B + qdot_hip x_B + (qdot_thigh + qdot_calf) R_x(q_hip) y_B (q, dq: the 12
    joint positions and velocities, gyro: w_WB in B)."""
    q = q.reshape(NUM_LEGS, 3)
    dq = dq.reshape(NUM_LEGS, 3)
    w_B = np.tile(gyro, (NUM_LEGS, 1))
    pitch_rate = dq[:, 1] + dq[:, 2]
    w_B[:, 0] += dq[:, 0]
    w_B[:, 1] += pitch_rate * np.cos(q[:, 0])
    w_B[:, 2] += pitch_rate * np.sin(q[:, 0])
    w_W = w_B @ R_WB.T
    return foot_radius * np.stack([w_W[:, 1], -w_W[:, 0], np.zeros(NUM_LEGS)], axis=1)


def filter_step(model: KalmanModel, x, P, heights, previous_contact, inputs, p_BF, jacobians):
    """One predict + correct; returns (x, P, touchdown heights, contact) or None when the
    result is not finite.

    x (18), P (18 x 18): the estimate and its covariance after the last step. heights (4):
    each foot's touchdown height; previous_contact (bool, 4): the last step's contact.
    inputs: the filter's inputs, a dict of R_WB (3 x 3), accel (3), gyro (3), q, dq (12),
    contact, progress (4) (LinearKalmanFilter._read_inputs). p_BF (4 x 3), jacobians
    (4 x 3 x 3): each foot's position in B and its leg's Jacobian at q."""
    R_WB = inputs["R_WB"]

    # Predict (a trusted foot rolls, the others are held still: their own kinematics
    # moves them).
    a_W = R_WB @ inputs["accel"] + _GRAVITY_W
    x = model.A @ x + model.B @ a_W
    trust = stance_trust(inputs["contact"], inputs["progress"], model.trust_window)
    if model.rolling_feet:
        v_roll_W = rolling_velocity(
            R_WB, inputs["q"], inputs["dq"], inputs["gyro"], model.foot_radius
        )
    else:
        v_roll_W = np.zeros((NUM_LEGS, 3))
    x[6:18] += (trust[:, None] * v_roll_W).reshape(-1) * model.period
    suspicion = 1.0 + (1.0 - trust) * HIGH_SUSPICION_FACTOR
    Q = np.concatenate([model.Q_base, np.repeat(model.Q_foot * suspicion, 3)])
    P = model.A @ P @ model.A.T
    P[_DIAGONAL] += Q

    # Measurements.
    v_rel_B = np.einsum("lij,lj->li", jacobians, inputs["dq"].reshape(NUM_LEGS, 3)) + cross_rows(
        inputs["gyro"], p_BF
    )
    p_rel_W = p_BF @ R_WB.T

    # A foot touching down: latch its height, from the kinematics and the predicted base
    # height.
    contact = inputs["contact"] >= 0.5
    touchdown = contact & ~previous_contact
    # ... and keep re-latching it while it settles (the trust window): a foot that
    # sinks or slides into place after the contact flag rose would otherwise leave its
    # first, too high, reading latched, and every step would add that to the height.
    settling = contact & (inputs["progress"] < model.trust_window)
    heights = np.where(touchdown | settling, x[2] + p_rel_W[:, 2], heights)
    v_base_W = v_roll_W - v_rel_B @ R_WB.T
    weight = trust[:, None]
    velocity_measured = (1.0 - weight) * x[3:6] + weight * v_base_W
    height_measured = (1.0 - trust) * x[8::3] + trust * heights
    y = np.concatenate([p_rel_W.reshape(-1), velocity_measured.reshape(-1), height_measured])
    R = np.concatenate(
        [
            np.full(12, model.R_position),
            np.repeat(model.R_velocity * suspicion, 3),
            model.R_height * suspicion,
        ]
    )

    # Correct.
    H = model.H
    HP = H @ P
    S = HP @ H.T
    S[np.diag_indices(MEASUREMENT_SIZE)] += R
    K = np.linalg.solve(S, HP).T
    x = x + K @ (y - H @ x)
    P = P - K @ HP
    P = 0.5 * (P + P.T)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
        return None
    return x, P, heights, contact
