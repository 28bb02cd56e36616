"""The body reference: the leg-reach limit (controller.body.max_leg_extension), the lead
bound and the walking plane's contact history."""

import unittest

import numpy as np
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator

from quad_drake.common.rotations import rotation_from_roll_pitch_yaw
from quad_drake.planning.body_reference import (
    BodyReference,
    BodyReferenceParams,
    reach_limited_height,
)
from quad_drake.robot.model import Robot, RobotConfig


class TestReachLimitedHeight(unittest.TestCase):
    def test_feet_within_reach_leave_the_height(self):
        height = reach_limited_height(
            p_WB=[0.0, 0.0, 0.3],
            rpy=(0.0, 0.0, 0.0),
            p_BS=[[0.0, 0.0, 0.0]],
            p_WF=[[0.05, 0.0, 0.0]],
            max_length=0.34,
        )
        self.assertEqual(height, 0.3)

    def test_foot_out_of_reach_lowers_the_base_to_exactly_the_reach(self):
        p_BS = np.array([[0.18, -0.13, 0.0], [-0.18, -0.13, 0.0]])
        rpy = (0.0, -0.45, 0.2)  # nose up, as on stairs
        p_WF = np.array([[0.35, -0.1, 0.15], [-0.2, -0.15, -0.05]])
        height = reach_limited_height(
            p_WB=[0.0, 0.0, 0.4], rpy=rpy, p_BS=p_BS, p_WF=p_WF, max_length=0.34
        )
        self.assertLess(height, 0.4)
        p_WS = np.array([0.0, 0.0, height]) + p_BS @ rotation_from_roll_pitch_yaw(*rpy).T
        lengths = np.linalg.norm(p_WS - p_WF, axis=1)
        # The farther foot (the hind one, lower) is exactly at the reach, the other within.
        assert_allclose(lengths.max(), 0.34, atol=1e-12)
        self.assertEqual(int(np.argmax(lengths)), 1)


class TestBodyReferenceReach(unittest.TestCase):
    """On stairs with three feet a tread up and the right hind foot (RR) still below, the
    walking plane through the four puts the body where RR cannot reach; with
    max_leg_extension the height reference comes down until it can."""

    def _desired_height(self, max_leg_extension, lowest_base_above_feet=0.15, contact=(1, 1, 1, 1)):
        robot = Robot(RobotConfig("a1"))
        params = BodyReferenceParams(
            max_leg_extension=max_leg_extension,
            plane_time_constant=0.0,
            height_offset=0.03,
            lowest_base_above_feet=lowest_base_above_feet,
        )
        dut = BodyReference(
            robot=robot, params=params, horizon_steps=4, mpc_dt=0.03, walking_plane=True
        )
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        p_WB = np.array([0.0, 0.0, 0.32])
        feet = robot.nominal_p_BF.copy()
        feet[:, 2] = 0.0
        feet[[0, 1, 3], 2] = 0.15  # FR, FL, RL on the upper tread
        feet[:, 0] += [0.05, 0.05, -0.05, 0.05]
        dut.base_state_input.FixValue(context, np.concatenate([[1, 0, 0, 0], p_WB, np.zeros(6)]))
        dut.command_input.FixValue(context, np.zeros(3))
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        dut.contact_input.FixValue(context, np.ones(4))
        simulator.AdvanceTo(1.0)  # past the start rise
        if not all(contact):
            # A leg reaching for a late contact: planned in stance, reported contact 0.
            dut.contact_input.FixValue(context, np.asarray(contact, dtype=float))
            simulator.AdvanceTo(1.5)
        desired = dut.desired_state_output.Eval(context)
        rpy, p_WC = desired[0:3], desired[3:6]
        p_WB = p_WC - rotation_from_roll_pitch_yaw(*rpy) @ robot.p_BCom_nominal
        p_WS = p_WB + robot.p_BS @ rotation_from_roll_pitch_yaw(*rpy).T
        return p_WB[2], np.linalg.norm(p_WS - feet, axis=1), robot.max_leg_reach

    def test_plane_height_out_of_reach_without_the_limit(self):
        _, lengths, reach = self._desired_height(0.0)
        self.assertGreater(lengths.max(), 0.85 * reach + 0.003)

    def test_limit_keeps_every_stance_foot_within_reach(self):
        free_height, _, _ = self._desired_height(0.0)
        height, lengths, reach = self._desired_height(0.85)
        self.assertLess(height, free_height)
        assert_allclose(lengths.max(), 0.85 * reach, atol=1e-9)

    def test_limit_keeps_a_reaching_foot_within_reach(self):
        """RR reaching for its tread (contact 0): the body still comes down until it can
        reach it, as when it stood there; with the stance feet alone it would rise out of
        its reach."""
        stance_height, _, reach = self._desired_height(0.85)
        height, lengths, _ = self._desired_height(0.85, contact=(1, 1, 0, 1))
        assert_allclose(height, stance_height, atol=1e-9)
        assert_allclose(lengths[2], 0.85 * reach, atol=1e-9)

    def test_limit_never_takes_the_base_below_the_floor_over_the_highest_foot(self):
        free_height, _, _ = self._desired_height(0.0)
        # Upper tread soles at 0.13 m: a floor 0.26 m over them is at 0.39 m, above the
        # reach-limited 0.387 m but below the plane's 0.392 m.
        height, _, _ = self._desired_height(0.85, lowest_base_above_feet=0.26)
        assert_allclose(height, 0.39, atol=1e-9)
        self.assertLess(height, free_height)
        # A floor above the plane's own height leaves that height.
        height, _, _ = self._desired_height(0.85, lowest_base_above_feet=0.5)
        assert_allclose(height, free_height, atol=1e-12)


class TestBodyReferenceLead(unittest.TestCase):
    """The integrated position reference leads a body that does not move by exactly
    max_position_error; on contact points rising 0.5 m per m the walking plane's height
    reference, taken at that position, rises by half the lead."""

    def _desired(self, max_position_error):
        robot = Robot(RobotConfig("a1"))
        params = BodyReferenceParams(max_position_error=max_position_error, plane_time_constant=0.0)
        dut = BodyReference(
            robot=robot, params=params, horizon_steps=4, mpc_dt=0.03, walking_plane=True
        )
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        feet = robot.nominal_p_BF.copy()
        feet[:, 2] = 0.5 * feet[:, 0]  # a flight's slope: 15 cm rise per 30 cm tread
        dut.base_state_input.FixValue(
            context, np.concatenate([[1, 0, 0, 0], [0.0, 0.0, 0.3], np.zeros(6)])
        )
        dut.command_input.FixValue(context, [0.3, 0.0, 0.0])
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        dut.contact_input.FixValue(context, np.ones(4))
        simulator.AdvanceTo(1.5)  # past the start rise; the lead has saturated
        desired = dut.desired_state_output.Eval(context)
        estimate = dut.mpc_state_output.Eval(context)
        return desired[3] - estimate[3], desired[4] - estimate[4], desired[5]

    def test_lead_is_bounded_and_raises_the_height_on_a_slope(self):
        lead_mit, lateral, height_mit = self._desired(0.1)
        assert_allclose(lead_mit, 0.1, atol=1e-9)
        assert_allclose(lateral, 0.0, atol=1e-12)
        lead, _, height = self._desired(0.05)
        assert_allclose(lead, 0.05, atol=1e-9)
        assert_allclose(height_mit - height, 0.5 * (lead_mit - lead), atol=1e-9)

    def test_negative_bound_is_refused(self):
        with self.assertRaisesRegex(ValueError, "controller.body.max_position_error"):
            BodyReferenceParams(max_position_error=-0.01).validate()


if __name__ == "__main__":
    unittest.main()
