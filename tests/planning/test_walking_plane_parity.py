"""The compiled plane fit against the numpy (SVD) one it replaced: random feet, tilted,
degenerate (collinear, coincident, wall-like) and with missing points."""

import unittest

import numpy as np

from quad_drake.planning.walking_plane import fit_walking_plane
from tests.reference import walking_plane as reference


class PlaneFitParityTest(unittest.TestCase):
    def test_random_feet(self):
        rng = np.random.default_rng(11)
        invalid = 0
        for trial in range(3000):
            points = rng.uniform([-0.3, -0.2, -0.3], [0.3, 0.2, 0.0], (4, 3))
            kind = trial % 6
            if kind == 1:  # collinear
                points[:, 1] = 0.0
                points[:, 2] = 0.5 * points[:, 0]
            elif kind == 2:  # nearly coincident
                points = points[0] + rng.normal(0, 0.002, (4, 3))
            elif kind == 3:  # a wall
                points[:, 0] = 0.1 + rng.normal(0, 0.001, 4)
            elif kind == 4:  # a missing foot
                points[rng.integers(4)] = np.nan
            elif kind == 5:  # two missing feet
                points[:2] = np.nan
            up = np.array([0.0, 0.0, 1.0]) if trial % 2 else np.array([0.1, -0.2, 1.0])
            got = fit_walking_plane(points, up=up)
            expected = reference.fit_walking_plane(points, up=up)
            self.assertEqual(got.valid, expected.valid)
            np.testing.assert_allclose(got.normal, expected.normal, rtol=0, atol=1e-9)
            self.assertAlmostEqual(got.offset, expected.offset, delta=1e-9)
            invalid += not got.valid
        self.assertGreater(invalid, 1000)
