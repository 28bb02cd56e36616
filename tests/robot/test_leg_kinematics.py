"""The analytic leg kinematics agree with Pinocchio's model of the same URDF.

quad_drake.robot.leg_kinematics works in the base frame B, legs FR, FL, RR, RL, joints in
project order. With the floating base at the identity pose, Pinocchio's world frame is B.
"""

import unittest

import numpy as np
import pinocchio as pin

from quad_drake.robot.leg_kinematics import (
    foot_positions_in_base,
    inverse_kinematics,
    leg_jacobians_in_base,
)
from quad_drake.robot.model import Robot, RobotConfig

NUM_SAMPLES = 20


class _LegKinematicsCases:
    """Test cases shared by the per-robot TestCase classes below (not collected alone)."""

    robot_name = None
    seed = None

    @classmethod
    def setUpClass(cls):
        cls.robot = Robot(RobotConfig(cls.robot_name))

    def setUp(self):
        self.rng = np.random.default_rng(self.seed)

    def _random_joint_positions(self):
        """12 joint angles drawn uniformly within the robot's joint limits."""
        return self.rng.uniform(self.robot.joint_lower_limits, self.robot.joint_upper_limits)

    def _random_ik_joint_positions(self, margin=0.05):
        """12 joint angles within limits, knee backward, foot well below the hip.

        The IK's branch puts each foot below its hip in the leg's sagittal plane (the hip
        angle is otherwise ambiguous); legs are redrawn until the foot is `margin` [m]
        below, so the hip angle is well conditioned.
        """
        robot = self.robot
        lower = robot.joint_lower_limits.reshape(4, 3)
        upper = robot.joint_upper_limits.reshape(4, 3)
        q = np.zeros((4, 3))
        for i, leg in enumerate(robot.legs):
            while True:
                q_leg = self.rng.uniform(lower[i], upper[i])
                _, q1, q2 = q_leg
                z_leg = -leg.thigh_length * np.cos(q1) - leg.calf_length * np.cos(q1 + q2)
                if q2 < 0 and z_leg < -margin:
                    q[i] = q_leg
                    break
        return q.reshape(12)

    def _pinocchio_feet_in_base(self, joint_positions):
        """Pinocchio's (p_BF 4x3, model, data, q) with the base at the identity pose."""
        model = self.robot.pinocchio_model
        data = model.createData()
        q = self.robot.pinocchio_q(joint_positions)
        pin.framesForwardKinematics(model, data, q)
        p_BF = np.array(
            [data.oMf[model.getFrameId(name)].translation for name in self.robot.foot_frame_names]
        )
        return p_BF, model, data, q

    def test_foot_positions_match_pinocchio(self):
        """foot_positions_in_base == Pinocchio's foot frames in B at random angles."""
        for _ in range(NUM_SAMPLES):
            joint_positions = self._random_joint_positions()
            dut = foot_positions_in_base(self.robot, joint_positions)
            expected, _, _, _ = self._pinocchio_feet_in_base(joint_positions)
            self.assertEqual(dut.shape, (4, 3))
            np.testing.assert_allclose(dut, expected, rtol=0, atol=1e-12)

    def test_jacobians_match_finite_differences(self):
        """leg_jacobians_in_base == central differences of foot_positions_in_base."""
        h = 1e-6
        for _ in range(NUM_SAMPLES):
            joint_positions = self._random_joint_positions()
            dut = leg_jacobians_in_base(self.robot, joint_positions)
            self.assertEqual(dut.shape, (4, 3, 3))
            expected = np.zeros((4, 3, 3))
            for leg in range(4):
                for joint in range(3):
                    delta = np.zeros(12)
                    delta[3 * leg + joint] = h
                    plus = foot_positions_in_base(self.robot, joint_positions + delta)
                    minus = foot_positions_in_base(self.robot, joint_positions - delta)
                    expected[leg, :, joint] = (plus[leg] - minus[leg]) / (2 * h)
                    # A leg's joints move only that leg's foot.
                    others = [i for i in range(4) if i != leg]
                    np.testing.assert_array_equal(plus[others], minus[others])
            np.testing.assert_allclose(dut, expected, rtol=0, atol=1e-8)

    def test_jacobians_match_pinocchio(self):
        """leg_jacobians_in_base == R_BF J_LOCAL[:3] of the leg's joint columns."""
        for _ in range(NUM_SAMPLES):
            joint_positions = self._random_joint_positions()
            dut = leg_jacobians_in_base(self.robot, joint_positions)
            _, model, data, q = self._pinocchio_feet_in_base(joint_positions)
            for leg, name in enumerate(self.robot.foot_frame_names):
                frame_id = model.getFrameId(name)
                J_local = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL)
                R_BF = data.oMf[frame_id].rotation
                columns = [
                    model.joints[model.getJointId(joint)].idx_v
                    for joint in self.robot.joint_names[3 * leg : 3 * leg + 3]
                ]
                expected = R_BF @ J_local[:3, columns]
                np.testing.assert_allclose(dut[leg], expected, rtol=0, atol=1e-12, err_msg=name)

    def test_inverse_kinematics_round_trip(self):
        """inverse_kinematics(foot_positions_in_base(q)) == q for knee-backward q."""
        for _ in range(NUM_SAMPLES):
            joint_positions = self._random_ik_joint_positions()
            p_BF = foot_positions_in_base(self.robot, joint_positions)
            dut = inverse_kinematics(self.robot, p_BF)
            self.assertEqual(dut.shape, (12,))
            np.testing.assert_allclose(dut, joint_positions, rtol=0, atol=1e-9)
            np.testing.assert_allclose(
                foot_positions_in_base(self.robot, dut), p_BF, rtol=0, atol=1e-9
            )
            self.assertTrue(np.all(dut.reshape(4, 3)[:, 2] < 0))

    def test_nominal_stance(self):
        """At the nominal stance every foot is below its hip and the base is above ground.

        Also: the stance is within joint limits, each foot is within reach, and, with the
        base at nominal_base_height, every foot sphere touches flat ground (Pinocchio).
        """
        robot = self.robot
        q_nominal = robot.nominal_joint_positions
        self.assertTrue(np.all(q_nominal >= robot.joint_lower_limits))
        self.assertTrue(np.all(q_nominal <= robot.joint_upper_limits))
        dut = foot_positions_in_base(robot, q_nominal)
        np.testing.assert_allclose(robot.nominal_p_BF, dut, rtol=0, atol=0)
        self.assertTrue(np.all(dut[:, 2] < robot.p_BH[:, 2]), msg=str(dut))
        self.assertGreater(robot.nominal_base_height, 0.0)
        hip_to_foot = np.linalg.norm(dut - robot.p_BH, axis=1)
        offsets = np.array([leg.thigh_offset_y for leg in robot.legs])
        self.assertTrue(np.all(hip_to_foot < np.hypot(robot.max_leg_reach, offsets)))

        model = robot.pinocchio_model
        data = model.createData()
        q = robot.pinocchio_q(q_nominal, p_WB=(0.0, 0.0, robot.nominal_base_height))
        pin.framesForwardKinematics(model, data, q)
        foot_bottoms = (
            np.array(
                [data.oMf[model.getFrameId(name)].translation[2] for name in robot.foot_frame_names]
            )
            - robot.foot_radius
        )
        np.testing.assert_allclose(foot_bottoms, np.zeros(4), rtol=0, atol=1e-12)

    def test_shoulders_are_the_thigh_joints_at_zero_hip_angle(self):
        """Robot.p_BS (the Raibert hips, the reach limit's shoulders) against Pinocchio's
        thigh joint origins with every joint at zero."""
        robot = self.robot
        model = robot.pinocchio_model
        data = model.createData()
        pin.forwardKinematics(model, data, robot.pinocchio_q(np.zeros(12)))
        thighs = np.array(
            [
                data.oMi[model.getJointId(f"{leg}_thigh_joint")].translation
                for leg in robot.leg_names
            ]
        )
        np.testing.assert_allclose(robot.p_BS, thighs, rtol=0, atol=1e-12)


class TestLegKinematicsA1(_LegKinematicsCases, unittest.TestCase):
    robot_name = "a1"
    seed = 11


class TestLegKinematicsGo1(_LegKinematicsCases, unittest.TestCase):
    robot_name = "go1"
    seed = 12


class TestLegKinematicsGo2(_LegKinematicsCases, unittest.TestCase):
    robot_name = "go2"
    seed = 13
