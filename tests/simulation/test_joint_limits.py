"""joint_limits.limit_intervals: runs of samples at a joint's position limit."""

import unittest

import numpy as np

from quad_drake.simulation.joint_limits import limit_intervals


class TestLimitIntervals(unittest.TestCase):
    def setUp(self):
        self.times = np.arange(0.0, 0.2, 0.002)  # 100 samples
        self.lower = np.full(12, -2.7)
        self.upper = np.full(12, -0.9)
        self.q = np.full((100, 12), -1.5)

    def test_a_straight_knee_is_one_interval_with_its_leg_joint_and_bound(self):
        self.q[20:51, 11] = -0.905  # RL calf within 0.01 of its upper limit, 30 ticks
        intervals = limit_intervals(self.times, self.q, self.lower, self.upper)
        self.assertEqual(len(intervals), 1)
        interval = intervals[0]
        self.assertEqual((interval.leg, interval.joint, interval.bound), ("RL", "calf", "upper"))
        self.assertAlmostEqual(interval.start, self.times[20])
        self.assertAlmostEqual(interval.end, self.times[50])
        self.assertAlmostEqual(interval.duration, 0.060)

    def test_tolerance_min_duration_and_order(self):
        self.q[60:70, 0] = -2.695  # FR hip at its lower limit, 18 ms (first to last sample)
        self.q[10:40, 4] = -0.92  # FL thigh 0.02 from the upper limit: outside 0.01
        self.q[80:, 2] = -0.9  # FR calf at the limit until the last sample, 38 ms
        found = limit_intervals(self.times, self.q, self.lower, self.upper)
        self.assertEqual(
            [(i.leg, i.joint, i.bound) for i in found],
            [("FR", "hip", "lower"), ("FR", "calf", "upper")],
        )
        self.assertAlmostEqual(found[0].duration, 0.018)
        self.assertAlmostEqual(found[1].end, self.times[-1])
        wider = limit_intervals(self.times, self.q, self.lower, self.upper, tolerance=0.03)
        self.assertEqual(wider[0].start, self.times[10])  # the thigh now counts, first
        longer = limit_intervals(self.times, self.q, self.lower, self.upper, min_duration=0.019)
        self.assertEqual([(i.leg, i.joint) for i in longer], [("FR", "calf")])

    def test_no_joint_at_a_limit_gives_nothing(self):
        self.assertEqual(limit_intervals(self.times, self.q, self.lower, self.upper), [])


if __name__ == "__main__":
    unittest.main()
