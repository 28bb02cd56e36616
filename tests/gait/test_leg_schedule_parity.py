"""The compiled leg schedule against the numpy one it replaced, over every library gait."""

import unittest

import numpy as np

from quad_drake.gait import gaits
from tests.reference import gaits as reference


class LegScheduleParityTest(unittest.TestCase):
    def test_library_gaits_at_random_and_boundary_phases(self):
        rng = np.random.default_rng(3)
        for name in gaits.GAIT_NAMES:
            gait = gaits.gait_named(name, 0.4)
            offsets = np.asarray(gait.stance_offsets, dtype=float)
            fractions = np.asarray(gait.stance_fractions, dtype=float)
            boundaries = np.concatenate([offsets, np.mod(offsets + fractions, 1.0)])
            phases = np.concatenate(
                [rng.uniform(-2.0, 3.0, 500), boundaries, boundaries + 1e-10, boundaries - 1e-10]
            )
            for sample in (phases, phases.reshape(4, -1), phases[7]):
                with self.subTest(gait=name, shape=np.shape(sample)):
                    got = gaits.leg_schedule(sample, offsets, fractions)
                    expected = reference.leg_schedule(sample, offsets, fractions)
                    np.testing.assert_array_equal(got[0], expected[0])
                    np.testing.assert_allclose(got[1], expected[1], rtol=0, atol=1e-12)
                    np.testing.assert_allclose(got[2], expected[2], rtol=0, atol=1e-12)
