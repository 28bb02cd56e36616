"""apps/bench.py's helpers: the timed systems' CPU sum of a run's timing adds every row's
own CPU time (the simulator row has none); the dispatch floor's no-op callbacks replace a
system's work and nothing outside their block."""

import unittest

import numpy as np
from pydrake.systems.framework import LeafSystem

from quad_drake.analysis.benchmarks import PARTS, timed_cpu_seconds
from quad_drake.analysis.dispatch_floor import no_op_callbacks


class _Counter(LeafSystem):
    """A discrete counter (+1 every 10 ms) with its doubled count as output."""

    def __init__(self):
        super().__init__()
        self._count = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(0.01, 0.0, self._update)
        self.output = self.DeclareVectorOutputPort("doubled", 1, self._calc_doubled)

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._count, context.get_discrete_state(self._count).value() + 1)

    def _calc_doubled(self, context, output):
        output.SetFromVector(2.0 * context.get_discrete_state(self._count).value() + 1.0)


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


class TestNoOpCallbacks(unittest.TestCase):
    def _advanced(self, dut):
        from pydrake.systems.analysis import Simulator

        simulator = Simulator(dut)
        simulator.AdvanceTo(0.1)
        context = simulator.get_context()
        return context.get_discrete_state_vector().value(), dut.output.Eval(context)

    def test_systems_built_inside_do_nothing(self):
        with no_op_callbacks():
            dut = _Counter()
        state, output = self._advanced(dut)
        np.testing.assert_array_equal(state, [0.0])
        np.testing.assert_array_equal(output, [0.0])

    def test_systems_built_after_work(self):
        with no_op_callbacks():
            pass
        state, output = self._advanced(_Counter())
        np.testing.assert_array_equal(state, [10.0])
        np.testing.assert_array_equal(output, [21.0])


if __name__ == "__main__":
    unittest.main()
