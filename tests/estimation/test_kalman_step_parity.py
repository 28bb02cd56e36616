"""The compiled Kalman step against the numpy one it replaced, on a recorded stairs climb."""

import unittest

import numpy as np

from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.estimation import kalman_step
from quad_drake.estimation.linear_kalman_filter import LinearKalmanFilterParams
from quad_drake.robot.model import Robot, RobotConfig
from tests.recorded import recorded_inputs
from tests.reference import kalman_step as reference
from tests.reference import leg_kinematics as reference_kinematics

PORTS = (
    "imu_orientation",
    "imu_angular_velocity",
    "imu_acceleration",
    "joint_positions",
    "joint_velocities",
    "contact",
    "stance_progress",
)


class KalmanStepParityTest(unittest.TestCase):
    def test_recorded_climb_matches_numpy_step(self):
        robot = Robot(RobotConfig("a1"))
        model = kalman_step.make_model(
            LinearKalmanFilterParams(), 0.002, foot_radius=robot.foot_radius, rolling_feet=True
        )
        recorded = recorded_inputs("state_estimator")
        state = recorded["state0"]
        self.assertEqual(state.size, kalman_step.FILTER_STATE_SIZE)
        x = state[0:18]
        P = state[18:342].reshape(18, 18)
        heights, previous = state[342:346], state[346:350] >= 0.5
        ticks = len(recorded["contact"])
        touchdowns = 0
        for tick in range(ticks):
            quaternion, gyro, accel, q, dq, contact, progress = (
                recorded[port][tick] for port in PORTS
            )
            updated, next_state = kalman_step.estimator_update(
                model.A,
                model.B,
                model.H,
                model.Q_base,
                model.constants,
                robot.leg_geometry,
                np.concatenate([x, P.reshape(-1), heights, previous, np.zeros(7), [1.0]]),
                quaternion,
                gyro,
                accel,
                q,
                dq,
                contact,
                progress,
            )
            unit = quaternion / np.linalg.norm(quaternion)
            R_WB = rotation_from_quaternion(unit)
            inputs = dict(
                R_WB=R_WB, accel=accel, gyro=gyro, q=q, dq=dq, contact=contact, progress=progress
            )
            x, P, new_heights, contact_now = reference.filter_step(
                model,
                x,
                P,
                heights,
                previous,
                inputs,
                reference_kinematics.foot_positions_in_base(robot, q),
                reference_kinematics.leg_jacobians_in_base(robot, q),
            )
            touchdowns += int(np.sum(contact_now & ~previous))
            heights, previous = new_heights, contact_now
            self.assertTrue(updated)
            expected = np.concatenate(
                [x, P.reshape(-1), heights, contact_now, unit, R_WB @ gyro, [1.0]]
            )
            np.testing.assert_allclose(next_state, expected, rtol=0, atol=1e-9)
        # The recording exercises touchdowns and swings, not only a stance.
        self.assertGreater(touchdowns, 4)

    def test_non_finite_input_leaves_state(self):
        robot = Robot(RobotConfig("a1"))
        model = kalman_step.make_model(
            LinearKalmanFilterParams(), 0.002, foot_radius=robot.foot_radius, rolling_feet=True
        )
        recorded = recorded_inputs("state_estimator")
        inputs = [recorded[port][0].copy() for port in PORTS]
        inputs[4][3] = np.nan
        state = recorded["state0"]
        updated, next_state = kalman_step.estimator_update(
            model.A,
            model.B,
            model.H,
            model.Q_base,
            model.constants,
            robot.leg_geometry,
            state,
            *inputs,
        )
        self.assertFalse(updated)
        np.testing.assert_array_equal(next_state, state)
