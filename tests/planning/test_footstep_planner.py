"""Raibert footholds (eq. 10): symmetric at rest, forward with speed, clamped to reach."""

import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.planning.footholds import raibert_footholds
from quad_drake.planning.footstep_planner import FootstepPlannerParams
from quad_drake.robot.model import Robot, RobotConfig
from tests.mirror import MIRROR_VECTOR, MIRRORED_LEGS


class TestRaibertFootholds(unittest.TestCase):
    def setUp(self):
        self.robot = Robot(RobotConfig("a1"))
        self.shoulders = self.robot.p_BH.copy()
        self.shoulders[:, 1] += [leg.thigh_offset_y for leg in self.robot.legs]
        self.params = FootstepPlannerParams()

    def footholds(self, *, v=(0.0, 0.0), command=(0.0, 0.0, 0.0), yaw=0.0, remaining=0.1):
        return raibert_footholds(
            p_BH_shoulders=self.shoulders,
            p_WB=np.array([1.0, 2.0, 0.27]),
            yaw=yaw,
            v_WB=np.array([*v, 0.0]),
            command=np.array(command),
            swing_remaining=np.full(4, remaining),
            stance_duration=np.full(4, 0.15),
            height=0.27,
            params=self.params,
            max_step=0.35 * self.robot.max_leg_reach,
        )

    def test_at_rest_under_the_shoulders(self):
        footholds = self.footholds()
        assert_allclose(footholds[:, :2], np.array([1.0, 2.0]) + self.shoulders[:, :2], atol=1e-12)

    def test_tracking_speed_steps_half_the_stance_ahead(self):
        """v = v_des = 0.5 m/s: p_f = hip(touchdown) + T_stance / 2 v."""
        footholds = self.footholds(v=(0.5, 0.0), command=(0.5, 0.0, 0.0), remaining=0.1)
        expected_x = 1.0 + self.shoulders[:, 0] + 0.5 * 0.1 + 0.15 / 2 * 0.5
        assert_allclose(footholds[:, 0], expected_x, atol=1e-12)

    def test_velocity_error_feedback_sign(self):
        """Moving faster than commanded steps further ahead (to brake)."""
        slow = self.footholds(v=(0.5, 0.0), command=(0.5, 0.0, 0.0))
        fast = self.footholds(v=(0.8, 0.0), command=(0.5, 0.0, 0.0))
        self.assertTrue(np.all(fast[:, 0] > slow[:, 0]))

    def test_step_clamped_to_reach(self):
        footholds = self.footholds(v=(5.0, 0.0), command=(0.0, 0.0, 0.0), remaining=0.0)
        hips = np.array([1.0, 2.0]) + self.shoulders[:, :2]
        steps = np.linalg.norm(footholds[:, :2] - hips, axis=1)
        assert_allclose(steps, 0.35 * self.robot.max_leg_reach, rtol=1e-12)

    def test_yaw_rotates_the_hips(self):
        yawed = self.footholds(yaw=np.pi / 2)
        assert_allclose(
            yawed[0, :2], [1.0 - self.shoulders[0, 1], 2.0 + self.shoulders[0, 0]], atol=1e-12
        )

    def test_mirrored_inputs_give_mirrored_footholds(self):
        """No side of its own: with y -> -y (legs FR <-> FL, RR <-> RL, the yaw, lateral
        speed and yaw rate negated) the footholds are the mirror image, for a turning,
        sideways-drifting step and per-leg swing times that differ."""
        shoulders = self.shoulders.copy()
        shoulders[[1, 3]] = shoulders[[0, 2]] * MIRROR_VECTOR  # exactly mirrored shoulders
        remaining = np.array([0.02, 0.05, 0.08, 0.11])
        stance = np.array([0.15, 0.16, 0.17, 0.18])

        def footholds(sign):
            order = MIRRORED_LEGS if sign < 0 else [0, 1, 2, 3]
            return raibert_footholds(
                p_BH_shoulders=shoulders,
                p_WB=np.array([1.0, 2.0 * sign, 0.27]),
                yaw=0.3 * sign,
                v_WB=np.array([0.4, 0.15 * sign, 0.0]),
                command=np.array([0.5, -0.1 * sign, 0.8 * sign]),
                swing_remaining=remaining[order],
                stance_duration=stance[order],
                height=0.27,
                params=self.params,
                max_step=0.35 * self.robot.max_leg_reach,
            )

        plain = footholds(+1)
        self.assertGreater(np.ptp(plain[:, 0] - shoulders[:, 0]), 0.01)  # legs step differently
        assert_allclose(footholds(-1), plain[MIRRORED_LEGS] * MIRROR_VECTOR, atol=1e-12)


class TestFollowTheLeader(unittest.TestCase):
    """Hind feet step where the front foot on their side stood (ours, for blind stairs)."""

    def test_snaps_hind_legs_within_radius_only(self):
        from quad_drake.planning.footholds import follow_the_leader

        raibert = np.array(
            [[0.9, -0.13, 0.02], [0.9, 0.13, 0.02], [0.52, -0.13, 0.02], [0.60, 0.13, 0.02]]
        )
        nan = [np.nan] * 3
        leaders = {
            2: np.array([[0.55, -0.12, 0.17], [0.40, -0.13, 0.02], nan]),
            3: np.array([[0.75, 0.13, 0.17], nan, nan]),
        }
        swing = np.array([True, True, True, True])
        footholds, snapped = follow_the_leader(raibert, leaders, swing, snap_radius=0.08)
        # RR: the nearest of FR's touchdowns (3 cm away) with its height.
        assert_allclose(footholds[2], [0.55, -0.12, 0.17], atol=0)
        # RL: FL's only touchdown is 15 cm ahead: outside the radius, Raibert kept.
        assert_allclose(footholds[3], raibert[3], atol=0)
        # Front legs are never moved.
        assert_allclose(footholds[:2], raibert[:2], atol=0)
        self.assertEqual(snapped.tolist(), [False, False, True, False])
        # A hind leg in stance is not moved either.
        stance_rr = np.array([True, True, False, True])
        footholds, snapped = follow_the_leader(raibert, leaders, stance_rr, snap_radius=0.08)
        assert_allclose(footholds[2], raibert[2], atol=0)
        self.assertFalse(snapped.any())


class TestBlockedSwing(unittest.TestCase):
    """A swing that touches down short of its foothold (it met a block it could not see)
    makes that leg's next swing rise first and higher (footstep.blocked_distance)."""

    def _run(self, touchdown_x):
        from pydrake.systems.analysis import Simulator

        from quad_drake.planning.footstep_planner import FootstepPlanner

        robot = Robot(RobotConfig("a1"))
        params = FootstepPlannerParams(blocked_distance=0.05)
        dut = FootstepPlanner(robot=robot, params=params)
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        p_WB = np.array([0.0, 0.0, 0.3])
        feet = robot.nominal_p_BF + p_WB
        dut.base_state_input.FixValue(context, np.concatenate([[1, 0, 0, 0], p_WB, np.zeros(6)]))
        dut.command_input.FixValue(context, [0.3, 0.0, 0.0])
        dut.swing_progress_input.FixValue(context, np.full(4, 0.5))
        dut.swing_duration_input.FixValue(context, np.full(4, 0.25))
        dut.stance_duration_input.FixValue(context, np.full(4, 0.25))
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        # FR swings (its foothold is ahead of the shoulder) ...
        dut.contact_input.FixValue(context, [0.0, 1.0, 1.0, 1.0])
        simulator.Initialize()
        simulator.AdvanceTo(0.01)
        foothold = dut.footholds_output.Eval(context).reshape(4, 3)[0].copy()
        # ... and touches down at touchdown_x, stands, then swings again.
        landed = feet.copy()
        landed[0, 0] = touchdown_x(foothold[0])
        dut.foot_positions_input.FixValue(context, landed.reshape(12))
        dut.contact_input.FixValue(context, np.ones(4))
        simulator.AdvanceTo(0.02)
        dut.contact_input.FixValue(context, [0.0, 1.0, 1.0, 1.0])
        simulator.AdvanceTo(0.03)
        return (
            dut.swing_lift_fractions_output.Eval(context),
            dut.swing_heights_output.Eval(context),
        )

    def test_short_touchdown_lifts_the_next_swing(self):
        fractions, heights = self._run(lambda x: x - 0.10)  # 10 cm short: blocked
        assert_allclose(fractions, [0.35, -1, -1, -1])
        assert_allclose(heights, [0.15, -1, -1, -1])

    def test_touchdown_at_the_foothold_does_not(self):
        fractions, heights = self._run(lambda x: x - 0.01)
        assert_allclose(fractions, -1.0)
        assert_allclose(heights, -1.0)
