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
