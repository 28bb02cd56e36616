"""Footfalls against the step noses (simulation/footfalls.py) and apps/footfalls.py."""

import csv
import math
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np
import pytest

from quad_drake.simulation.footfalls import classify_footfall, footfalls, touchdown_ticks
from quad_drake.terrain.terrains import Stairs

ROOT = Path(__file__).resolve().parents[2]
RADIUS = 0.02


class TestClassifyFootfall(unittest.TestCase):
    def setUp(self):
        self.stairs = Stairs(step_height=0.15, step_depth=0.30, num_steps=3, start_x=0.8)

    def test_tread_past_the_riser(self):
        kind, riser, u_nose, sole = classify_footfall(
            self.stairs, np.array([0.9, 0.0, 0.15 + RADIUS]), RADIUS
        )
        self.assertEqual((kind, riser), ("tread", 0))
        self.assertAlmostEqual(u_nose, 0.10)
        self.assertAlmostEqual(sole, 0.0)

    def test_sphere_on_the_nose_corner(self):
        # Centre 5 mm short of the riser's plane, resting on its top edge.
        offset = 0.005
        p_WF = np.array([1.1 - offset, 0.0, 0.30 + math.sqrt(RADIUS**2 - offset**2)])
        kind, riser, u_nose, _ = classify_footfall(self.stairs, p_WF, RADIUS)
        self.assertEqual((kind, riser), ("nose", 1))
        self.assertAlmostEqual(u_nose, -offset)

    def test_against_the_riser_face(self):
        kind, riser, u_nose, sole = classify_footfall(
            self.stairs, np.array([0.8 - RADIUS, 0.0, 0.08]), RADIUS
        )
        self.assertEqual((kind, riser), ("riser_face", 0))
        self.assertAlmostEqual(u_nose, -RADIUS)
        self.assertAlmostEqual(sole, 0.06)  # above the lower tread under the centre

    def test_descending_upper_side_is_before_the_riser(self):
        down = Stairs(step_height=0.15, step_depth=0.30, num_steps=3, start_x=0.8, descending=True)
        top = down.levels()[0]
        # Just past the first riser going down, 1 cm over the lower tread, on the corner.
        kind, _, u_nose, _ = classify_footfall(
            down, np.array([0.81, 0.0, top + math.sqrt(RADIUS**2 - 0.01**2)]), RADIUS
        )
        self.assertAlmostEqual(u_nose, -0.01)
        self.assertEqual(kind, "nose")
        kind, _, u_nose, _ = classify_footfall(down, np.array([0.7, 0.0, top + RADIUS]), RADIUS)
        self.assertEqual(kind, "tread")
        self.assertAlmostEqual(u_nose, 0.10)


class TestFootfalls(unittest.TestCase):
    def test_rising_edges_only(self):
        contact = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [0, 1, 0, 0], [1, 1, 0, 1]])
        self.assertEqual(touchdown_ticks(contact), [(1, 1), (3, 0), (3, 3)])

    def test_each_touchdown_classified_at_its_tick(self):
        stairs = Stairs(step_height=0.15, step_depth=0.30, num_steps=3, start_x=0.8)
        times = np.array([0.0, 0.002, 0.004])
        p_WF = np.zeros((3, 4, 3))
        p_WF[:, :, 2] = RADIUS
        p_WF[2, 0] = [0.8 - RADIUS, 0.0, 0.10]  # FR against the first riser
        contact = np.array([[1, 1, 1, 1], [0, 1, 1, 1], [1, 1, 1, 1]])
        falls = footfalls(stairs, times, p_WF, contact, RADIUS)
        self.assertEqual(len(falls), 1)
        self.assertEqual((falls[0].leg, falls[0].kind, falls[0].time), ("FR", "riser_face", 0.004))


class TestFootfallsApp(unittest.TestCase):
    def _run(self, *args):
        return subprocess.run(
            [sys.executable, str(ROOT / "apps" / "footfalls.py"), *args],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=300,
        )

    @pytest.mark.slow
    def test_refuses_a_terrain_without_noses(self):
        result = self._run("--scenario", "trot_flat", "--duration", "1")
        self.assertEqual(result.returncode, 2)
        self.assertIn("terrain must be !Stairs", result.stderr)
        self.assertNotIn("Traceback", result.stderr)

    @pytest.mark.slow
    def test_flat_approach_footfalls_are_on_the_ground(self):
        """Before the flight (the front feet reach it after ~3 s) every footfall of every
        leg is on a tread at ground level."""
        with tempfile.TemporaryDirectory() as out:
            path = Path(out) / "footfalls.csv"
            result = self._run(
                "--scenario",
                "stairs_blind_15cm",
                "--duration",
                "2.6",
                "--quiet",
                "--csv",
                str(path),
            )
            self.assertEqual(result.returncode, 0, result.stderr)
            rows = list(csv.DictReader(path.open()))
        self.assertEqual({row["leg"] for row in rows}, {"FR", "FL", "RR", "RL"})
        for row in rows:
            self.assertEqual(row["kind"], "tread", row)
            self.assertLess(abs(float(row["sole_above_ground"])), 0.01, row)
            self.assertLess(float(row["u_nose"]), 0.0, row)  # all short of the first riser


if __name__ == "__main__":
    unittest.main()
