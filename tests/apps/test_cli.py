"""The apps' command-line contract: reports, exit codes, one-line errors."""

import json
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _simulate(*args):
    return subprocess.run(
        [sys.executable, str(ROOT / "apps" / "simulate.py"), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )


class TestSimulateCli(unittest.TestCase):
    @pytest.mark.slow
    def test_report_and_resolved_scenario_are_written(self):
        """--report writes every report key simulation/report.py lists, and the resolved
        scenario."""
        with tempfile.TemporaryDirectory() as out:
            report_path = Path(out) / "r.json"
            result = _simulate(
                "--scenario",
                "stand",
                "--duration",
                "2",
                "--no-meshcat",
                "--report",
                str(report_path),
                "--seed",
                "7",
            )
            self.assertEqual(result.returncode, 0, result.stderr)
            report = json.loads(report_path.read_text())
            for key in (
                "scenario",
                "robot",
                "seed",
                "sim_time_s",
                "wall_time_s",
                "realtime_factor",
                "fell",
                "fall_reason",
                "success",
                "final_base_position_W",
                "distance_travelled_m",
                "steps_climbed",
                "velocity_tracking_rms_mps",
                "yaw_rate_tracking_rms_radps",
                "base_height_rms_error_m",
                "pitch_rms_error_rad",
                "roll_rms_error_rad",
                "estimator",
                "timing",
            ):
                self.assertIn(key, report)
            self.assertEqual(report["seed"], 7)
            self.assertAlmostEqual(report["sim_time_s"], 2.0, places=2)
            self.assertFalse(report["fell"])
            resolved = Path(out) / "r.scenario.yaml"
            self.assertIn("seed: 7", resolved.read_text())

    @pytest.mark.slow
    def test_bad_input_exits_2_naming_the_key(self):
        for text, key in (
            ("terrain: !Stairs {step_height: -0.1}", "terrain.step_height"),
            ("robot: {name: spot}", "robot.name"),
            ("durration: 3", "durration"),
        ):
            with self.subTest(text=text):
                result = _simulate("--scenario", "stand", "--scenario-text", text)
                self.assertEqual(result.returncode, 2)
                self.assertIn(key, result.stderr)
                self.assertNotIn("Traceback", result.stderr)
                self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)

    def test_bad_files_and_numbers_exit_2_in_one_line(self):
        with tempfile.TemporaryDirectory() as out:
            as_list = Path(out) / "list.yaml"
            as_list.write_text("[1, 2]\n")
            as_scalar = Path(out) / "scalar.yaml"
            as_scalar.write_text("3\n")
            for args, key in (
                (["--duration", "nan"], "--duration"),
                (["--duration", "inf"], "--duration"),
                (["--scenario-file", out], "--scenario-file"),
                (["--scenario-file", str(as_list)], "--scenario-file"),
                (["--scenario-file", str(as_scalar)], "--scenario-file"),
                (
                    ["--scenario-text", "command: !VelocitySchedule {points: [[1.0, 9.0, 0, 0]]}"],
                    "command.points[0]",
                ),
                (["--scenario-text", "plant_config: {time_step: 0.5}"], "plant_config.time_step"),
            ):
                with self.subTest(args=args):
                    result = _simulate("--scenario", "trot_flat", *args)
                    self.assertEqual(result.returncode, 2, result.stdout + result.stderr)
                    self.assertIn(key, result.stderr)
                    self.assertNotIn("Traceback", result.stderr)
                    self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)


class TestRunEnds(unittest.TestCase):
    """Ctrl-C and leaving the terrain end a run with its report, neither as a fall."""

    def test_yaml_exponent_floats_are_numbers(self):
        from quad_drake.scenario import load_scenario

        scenario = load_scenario(scenario_name="stand", scenario_text="duration: 1e3")
        self.assertEqual(scenario.duration, 1000.0)
        scenario = load_scenario(scenario_name="stand", scenario_text="friction: 5E-1")
        self.assertEqual(scenario.friction, 0.5)

    def test_interrupted_run_reports_what_ran(self):
        from unittest import mock

        from quad_drake.scenario import load_scenario
        from quad_drake.simulation import runner

        def advance_then_interrupt(sim, scenario, simulator, duration, progress):
            simulator.AdvanceTo(0.05)
            raise KeyboardInterrupt

        scenario = load_scenario(scenario_name="stand")
        with mock.patch.object(runner, "_advance", advance_then_interrupt):
            report = runner.run_scenario(scenario, "stand", runner.RunOptions(duration=2.0))
        self.assertTrue(report["interrupted"])
        self.assertFalse(report["success"])
        self.assertAlmostEqual(report["sim_time_s"], 0.05, delta=0.011)

    def test_leaving_the_terrain_is_not_a_fall(self):
        from quad_drake.scenario import load_scenario
        from quad_drake.simulation.report import verdict
        from quad_drake.simulation.runner import RunOptions, run_scenario

        scenario = load_scenario(scenario_name="stand", scenario_text="initial_state: {x: 14.8}")
        report = run_scenario(scenario, "stand", RunOptions(duration=1.0))
        self.assertTrue(report["left_terrain"])
        self.assertFalse(report["fell"])
        self.assertFalse(report["success"])
        self.assertLess(report["sim_time_s"], 0.2)  # the run stopped there
        self.assertTrue(verdict(report).startswith("LEFT THE TERRAIN"))
