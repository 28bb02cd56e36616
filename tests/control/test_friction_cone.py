"""control/friction_cone.py: the pyramid and the inscribed octagon."""

import math
import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.control.friction_cone import (
    clip_into_cone,
    foot_constraint_rows,
    friction_rows,
    friction_violation,
)


class TestFrictionCone(unittest.TestCase):
    def test_rows(self):
        self.assertEqual(friction_rows(0.6, "pyramid").shape, (4, 3))
        self.assertEqual(friction_rows(0.6, "octagon").shape, (8, 3))
        A, b = foot_constraint_rows(friction_rows(0.6, "pyramid"), 5.0, 150.0)
        assert_allclose(A[-2:], [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
        assert_allclose(b, [0.0, 0.0, 0.0, 0.0, 150.0, -5.0])
        with self.assertRaisesRegex(ValueError, "friction_cone"):
            friction_rows(0.6, "circle")

    def test_octagon_is_inside_the_cone_and_the_pyramid_is_not(self):
        mu, fz = 0.5, 100.0
        angles = np.linspace(0.0, 2 * math.pi, 721)
        # On the cone's boundary: the octagon's vertices touch it (violation 0), every
        # other direction is outside it; the pyramid admits all of them.
        boundary = np.column_stack([mu * fz * np.cos(angles), mu * fz * np.sin(angles),
                                    np.full_like(angles, fz)])
        octagon = friction_violation(boundary, friction_rows(mu, "octagon"))
        self.assertGreaterEqual(octagon.min(), -1e-9)
        vertices = np.isclose(np.mod(angles - math.pi / 8, math.pi / 4), 0.0, atol=1e-9)
        assert_allclose(octagon[vertices], 0.0, atol=1e-9)
        self.assertTrue(np.all(friction_violation(boundary, friction_rows(mu, "pyramid")) <= 1e-9))
        # The pyramid's corner is 41 % past the cone.
        corner = np.array([[mu * fz, mu * fz, fz]])
        self.assertLessEqual(friction_violation(corner, friction_rows(mu, "pyramid"))[0], 1e-9)
        self.assertAlmostEqual(np.hypot(*corner[0, :2]) / (mu * fz), math.sqrt(2))

    def test_clip(self):
        rng = np.random.default_rng(0)
        forces = rng.normal(size=(200, 3)) * [80.0, 80.0, 60.0] + [0.0, 0.0, 60.0]
        forces[:, 2] = np.abs(forces[:, 2])
        for cone in ("pyramid", "octagon"):
            rows = friction_rows(0.6, cone)
            clipped = clip_into_cone(forces, rows)
            self.assertTrue(np.all(friction_violation(clipped, rows) <= 1e-9), cone)
            assert_allclose(clipped[:, 2], forces[:, 2])
            inside = friction_violation(forces, rows) <= 0
            assert_allclose(clipped[inside], forces[inside])
            # Scaled, not turned: the tangential direction is kept.
            cross = clipped[:, 0] * forces[:, 1] - clipped[:, 1] * forces[:, 0]
            assert_allclose(cross, 0.0, atol=1e-9)
        octagon = clip_into_cone(forces, friction_rows(0.6, "octagon"))
        self.assertLessEqual((np.hypot(octagon[:, 0], octagon[:, 1])
                              - 0.6 * octagon[:, 2]).max(), 1e-9)


if __name__ == "__main__":
    unittest.main()
