"""control/contact_force_limits.py: the friction pyramid's rows, its violation and the clip."""

import math
import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.control.contact_force_limits import (
    clip_into_cone,
    foot_constraint_rows,
    friction_rows,
    friction_violation,
)


class TestFrictionCone(unittest.TestCase):
    def test_rows(self):
        self.assertEqual(friction_rows(0.6).shape, (4, 3))
        A, b = foot_constraint_rows(friction_rows(0.6), 5.0, 150.0)
        assert_allclose(A[-2:], [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
        assert_allclose(b, [0.0, 0.0, 0.0, 0.0, 150.0, -5.0])

    def test_pyramid_circumscribes_the_cone(self):
        mu, fz = 0.5, 100.0
        angles = np.linspace(0.0, 2 * math.pi, 721)
        # Every force on the cone's boundary is admitted, and the pyramid's corner is 41 %
        # past the cone.
        boundary = np.column_stack(
            [mu * fz * np.cos(angles), mu * fz * np.sin(angles), np.full_like(angles, fz)]
        )
        self.assertTrue(np.all(friction_violation(boundary, friction_rows(mu)) <= 1e-9))
        corner = np.array([[mu * fz, mu * fz, fz]])
        self.assertLessEqual(friction_violation(corner, friction_rows(mu))[0], 1e-9)
        self.assertAlmostEqual(np.hypot(*corner[0, :2]) / (mu * fz), math.sqrt(2))
        # Just past a face: violated by the excess.
        outside = np.array([[mu * fz + 2.0, 0.0, fz]])
        assert_allclose(friction_violation(outside, friction_rows(mu)), [2.0])

    def test_clip(self):
        rng = np.random.default_rng(0)
        forces = rng.normal(size=(200, 3)) * [80.0, 80.0, 60.0] + [0.0, 0.0, 60.0]
        forces[:, 2] = np.abs(forces[:, 2])
        rows = friction_rows(0.6)
        clipped = clip_into_cone(forces, rows)
        self.assertTrue(np.all(friction_violation(clipped, rows) <= 1e-9))
        assert_allclose(clipped[:, 2], forces[:, 2])
        inside = friction_violation(forces, rows) <= 0
        assert_allclose(clipped[inside], forces[inside])
        # Scaled, not turned: the tangential direction is kept.
        cross = clipped[:, 0] * forces[:, 1] - clipped[:, 1] * forces[:, 0]
        assert_allclose(cross, 0.0, atol=1e-9)


if __name__ == "__main__":
    unittest.main()
