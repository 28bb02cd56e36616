"""The compiled Raibert footholds against the numpy ones they replaced, on random states and
commands (turning, fast enough to hit the step clamp)."""

import unittest

import numpy as np

from quad_drake.planning.footholds import raibert_footholds
from quad_drake.planning.footstep_planner import FootstepPlannerParams
from tests.reference import footholds as reference


class RaibertParityTest(unittest.TestCase):
    def test_random_states(self):
        rng = np.random.default_rng(5)
        clamped = 0
        params = FootstepPlannerParams()
        for _ in range(2000):
            inputs = dict(
                p_BH_shoulders=rng.uniform([-0.2, -0.15, -0.05], [0.2, 0.15, 0.05], (4, 3)),
                p_WB=rng.uniform(-2.0, 2.0, 3),
                yaw=rng.uniform(-np.pi, np.pi),
                v_WB=rng.normal(0, 0.8, 3),
                command=rng.normal(0, [0.6, 0.3, 1.0]),
                swing_remaining=rng.uniform(0.0, 0.2, 4),
                stance_duration=rng.uniform(0.1, 0.3, 4),
                height=rng.uniform(0.0, 0.35),
                params=params,
                max_step=0.12,
            )
            got = raibert_footholds(**inputs)
            expected = reference.raibert_footholds(**inputs)
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
            # The clamp to max_step bound some of these steps.
            unclamped = reference.raibert_footholds(**{**inputs, "max_step": 1e3})
            clamped += int(np.any(np.abs(unclamped - expected) > 1e-9))
        self.assertGreater(clamped, 100)
