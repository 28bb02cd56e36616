"""apps/bench.py profile's accounting: every timed system of the loop appears, parts are
labelled with their parent, and the systems' own CPU shares and the rest's add up to the
run's."""

import unittest

import pytest

from quad_drake.analysis.benchmarks import PARTS, cpu_profile


@pytest.mark.slow
class TestCpuProfile(unittest.TestCase):
    def test_shares_add_up(self):
        profile = cpu_profile(sim_seconds=0.2, scenario_name="trot_flat")
        systems = profile["systems"]
        for name in (
            "whole_body_controller",
            "swing_controller",
            "state_estimator",
            "gait_scheduler",
            "convex_mpc",
            "motor_drivers",
        ):
            self.assertIn(name, systems)
        self.assertAlmostEqual(
            sum(row["share"] for row in systems.values()) + profile["rest_share"], 1.0, places=9
        )
        self.assertGreater(profile["rest_share"], 0.0)
        for name, parent in PARTS.items():
            if name in systems:
                self.assertEqual(systems[name]["part_of"], parent)
        # 500 Hz systems ran once per 2 ms tick over 0.2 s (ticks at 0, 2, ..., 198 ms).
        self.assertEqual(systems["whole_body_controller"]["count"], 100)


if __name__ == "__main__":
    unittest.main()
