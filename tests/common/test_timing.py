"""The timing registry: a timed call's CPU time is its own, the timed calls inside it
excluded, so the names' CPU times add up to the work done."""

import time
import unittest

from quad_drake.common.timing import reset_timing, timed, timing_summary


def _spin(seconds: float):
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


class TimingTest(unittest.TestCase):
    def test_nested_calls_count_once(self):
        reset_timing()
        inner = timed("test_inner")(lambda: _spin(0.02))

        @timed("test_outer")
        def outer():
            _spin(0.01)
            inner()

        start = time.thread_time()
        for _ in range(3):
            outer()
        elapsed = time.thread_time() - start
        summary = timing_summary()
        self.assertAlmostEqual(summary["test_inner"]["cpu_s"], 0.06, delta=0.01)
        self.assertAlmostEqual(summary["test_outer"]["cpu_s"], 0.03, delta=0.01)
        # Nothing counted twice: the two add up to the time spent.
        total = summary["test_inner"]["cpu_s"] + summary["test_outer"]["cpu_s"]
        self.assertLessEqual(total, elapsed + 1e-9)
        self.assertGreater(total, 0.95 * elapsed - 1e-3)
        # Wall time is the whole call's.
        self.assertGreater(summary["test_outer"]["total_s"], summary["test_inner"]["total_s"])
        reset_timing()
