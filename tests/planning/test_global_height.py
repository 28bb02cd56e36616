"""The global height heuristic (paper Fig. 4): a least-squares ground line along a known
flight of stairs, and the body height and pitch that follow it."""

import math
import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.planning.global_height import GlobalHeightLine, fit_global_height_line
from quad_drake.terrain.terrains import Stairs


class TestGlobalHeightLine(unittest.TestCase):
    def test_fit_recovers_the_stairs_slope(self):
        stairs = Stairs(step_height=0.15, step_depth=0.30, num_steps=5, start_x=0.8)
        line = fit_global_height_line(stairs)
        self.assertAlmostEqual(line.slope, 0.5, delta=0.02)
        # From half a tread before the first riser to half a tread past the last.
        self.assertAlmostEqual(line.start_u, 0.65, delta=1e-9)
        self.assertAlmostEqual(line.end_u, 0.8 + 4 * 0.30 + 0.15, delta=1e-9)
        # The line runs through the middle of every riser (the least-squares line of a
        # staircase sampled symmetrically).
        risers = 0.8 + 0.3 * np.arange(5)
        assert_allclose(line.height(risers), 0.15 * (np.arange(5) + 0.5), atol=0.02)

    def test_descending_has_negative_slope(self):
        stairs = Stairs(
            step_height=0.15, step_depth=0.30, num_steps=5, start_x=0.8, descending=True
        )
        self.assertAlmostEqual(fit_global_height_line(stairs).slope, -0.5, delta=0.02)

    def test_reference_height_and_pitch(self):
        line = GlobalHeightLine(start_u=1.0, end_u=2.0, start_height=0.0, slope=0.5)
        # Flat before the slope: level, height above the line.
        z, pitch = line.reference((0.2, 0.0), 0.3, 0.36)
        self.assertAlmostEqual(z, 0.3)
        self.assertAlmostEqual(pitch, 0.0)
        # On the slope: nose up by atan(0.5), the height along the normal.
        z, pitch = line.reference((1.5, 0.0), 0.3, 0.36)
        angle = math.atan(0.5)
        self.assertAlmostEqual(pitch, -angle)
        self.assertAlmostEqual(z, 0.25 + 0.3 / math.cos(angle))
        # Half on: between.
        _, pitch = line.reference((1.0, 0.0), 0.3, 0.36)
        self.assertTrue(-angle < pitch < 0.0)

    def test_yawed_flight(self):
        stairs = Stairs(step_height=0.15, step_depth=0.30, num_steps=5, start_x=0.8, yaw_deg=10.0)
        line = fit_global_height_line(stairs)
        # A point on the flight's axis 1 m past the first riser.
        yaw = math.radians(10.0)
        point = (0.8 + math.cos(yaw) * 1.0, math.sin(yaw) * 1.0)
        self.assertAlmostEqual(line.along(point) - line.start_u, 1.15, delta=1e-9)
