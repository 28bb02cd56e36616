"""apps/bench.py's pure helpers: the timed systems' CPU sum of a run's timing adds every
row's own CPU time (the simulator row has none)."""

import unittest

from quad_drake.analysis.benchmarks import PARTS, timed_cpu_seconds


def _row(cpu_s: float) -> dict:
    """A timing_summary row with the CPU time cpu_s [s]."""
    return {"count": 10, "median_ms": 0.1, "p99_ms": 0.2, "total_s": cpu_s, "cpu_s": cpu_s}


class TestTimedCpuSeconds(unittest.TestCase):
    def test_sums_the_top_level_systems(self):
        timing = {"state_estimator": _row(0.25), "convex_mpc": _row(0.5)}
        self.assertAlmostEqual(timed_cpu_seconds(timing), 0.75)

    def test_parts_add_their_own_time(self):
        parents = set(PARTS.values())
        timing = {parent: _row(0.4) for parent in parents}
        timing.update({name: _row(0.1) for name in PARTS})
        self.assertAlmostEqual(timed_cpu_seconds(timing), 0.4 * len(parents) + 0.1 * len(PARTS))

    def test_the_simulator_row_has_no_cpu_time(self):
        timing = {
            "motor_drivers": _row(0.125),
            "simulator": {"count": 1, "median_ms": 3e3, "p99_ms": 3e3, "total_s": 3.0},
        }
        self.assertAlmostEqual(timed_cpu_seconds(timing), 0.125)

    def test_empty_timing_is_zero(self):
        self.assertEqual(timed_cpu_seconds({}), 0.0)


if __name__ == "__main__":
    unittest.main()
