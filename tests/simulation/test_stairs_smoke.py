"""Smoke tests for the paper's scenarios (F4): the blind stairs and the balance case, for a
short time, judged by the report; and the baseline switch."""

import dataclasses
import unittest

import pytest

from quad_drake.scenario import load_scenario
from quad_drake.simulation.runner import RunOptions, run_scenario


def _run(name, duration):
    """The named scenario's report after `duration` simulated seconds."""
    return run_scenario(load_scenario(scenario_name=name), name, RunOptions(duration=duration))


class TestPaperScenarios(unittest.TestCase):
    @pytest.mark.slow
    def test_stairs_blind_15cm_walks_to_the_stairs(self):
        # 3.5 s: the rise, the weighing, the start of the trot and the strides to the first
        # riser (0.8 m ahead), every modification on; the stair model has found at most
        # that riser, within 5 cm of where it is.
        report = _run("stairs_blind_15cm", 3.5)
        self.assertFalse(report["fell"], report["fall_reason"])
        self.assertGreater(report["final_base_position_W"][0], 0.3)
        model = report["stair_model"]
        self.assertLessEqual(model["risers_found"], 1)
        for row in model["by_front_touchdown"]:
            self.assertLess(row["riser_x_error_m"], 0.05)
        self.assertEqual(report["mpc"]["failures"], 0)
        self.assertEqual(report["wbic"]["fallbacks"], 0)

    @pytest.mark.slow
    def test_stairs_down_15cm_walks_to_the_first_drop(self):
        # The descent's own controller (8 cm swings, rolling-feet estimator) on the top
        # landing: it trots to the edge without falling, the estimate close to the truth.
        report = _run("stairs_down_15cm", 3.5)
        self.assertFalse(report["fell"], report["fall_reason"])
        self.assertGreater(report["final_base_position_W"][0], 0.3)
        self.assertLess(report["estimator"]["position_rms_m"], 0.02)
        self.assertEqual(report["mpc"]["failures"], 0)

    @pytest.mark.slow
    def test_stairs_perceptive_go2_walks_to_the_stairs(self):
        # The Go2 with the A1's perceptive controller and its own identified heuristics.
        report = _run("stairs_perceptive_go2", 3.5)
        self.assertEqual(report["robot"], "go2")
        self.assertFalse(report["fell"], report["fall_reason"])
        self.assertGreater(report["final_base_position_W"][0], 0.3)
        self.assertEqual(report["mpc"]["failures"], 0)

    @pytest.mark.slow
    def test_balance_step_puts_the_right_front_paw_on_the_block(self):
        report = _run("balance_step", 4.0)
        self.assertFalse(report["fell"], report["fall_reason"])
        # Stopped (the command ends at 2.5 s) with the body level within a few degrees.
        self.assertLess(report["pitch_rms_error_rad"], 0.1)
        self.assertLess(report["roll_rms_error_rad"], 0.1)
        # Stepping in place with one foot 10 cm up: the Kalman filter's height does not
        # drift (it did by ~2 mm a step when a foot's settling stayed latched).
        self.assertLess(report["estimator"]["height_rms_m"], 0.02)


class TestBaselineSwitch(unittest.TestCase):
    def test_baseline_turns_every_modification_off(self):
        scenario = load_scenario(
            scenario_name="stairs_blind_15cm", scenario_text="controller: {baseline: true}"
        )
        modified = load_scenario(scenario_name="stairs_blind_15cm").controller.resolved()
        resolved = scenario.controller.resolved()
        self.assertTrue(modified.early_contact and modified.walking_plane)
        for key in (
            "early_contact",
            "walking_plane",
            "pitch_roll_heuristics",
            "global_height_heuristic",
        ):
            self.assertFalse(getattr(resolved, key), key)
        self.assertFalse(resolved.footstep.follow_the_leader)
        self.assertEqual(resolved.footstep.foothold_height, "stance_mean")
        self.assertGreater(modified.swing.stub_distance, 0.0)
        # The blind climber's own parts: the stair model, the speed limit on its steps and
        # the weighing.
        self.assertTrue(modified.stair_model.enabled and modified.speed_limit.enabled)
        self.assertTrue(modified.mass.enabled)
        self.assertFalse(resolved.stair_model.enabled or resolved.speed_limit.enabled)
        self.assertFalse(resolved.mass.enabled)
        self.assertEqual(resolved.swing.stub_distance, 0.0)
        self.assertEqual(resolved.swing.lift_fraction, 0.0)
        balance = load_scenario(
            scenario_name="balance_step", scenario_text="controller: {baseline: true}"
        )
        self.assertGreater(
            load_scenario(scenario_name="balance_step").controller.footstep.blocked_distance, 0.0
        )
        self.assertEqual(balance.controller.resolved().footstep.blocked_distance, 0.0)
        # Timing, gains and the swing height are the scenario's, not the modification's.
        self.assertEqual(resolved.schedule, modified.schedule)
        self.assertEqual(resolved.swing.height, modified.swing.height)
        self.assertEqual(resolved.whole_body, modified.whole_body)
        self.assertEqual(
            dataclasses.replace(resolved, baseline=False).resolved(),
            dataclasses.replace(resolved, baseline=False),
        )
