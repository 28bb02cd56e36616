"""The blind stair model's inference on scripted walks: a four-legged trot over a known
flight (regular, irregular, descending, with a missed riser, a stub against a face and a
jump of the estimate), fed foot positions and contacts tick by tick as the controller
would; the model's risers, rises and tread are compared with the truth."""

import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.terrain import stair_inference as si

RADIUS = 0.02
DT = 0.002
PRIOR_TREAD = 0.28
HIP_X = 0.19
HIP_Y = 0.13


class _Flight:
    """The truth: risers at stations, each followed by the level height after it."""

    def __init__(self, risers, heights):
        self.risers = np.asarray(risers, dtype=float)
        self.heights = np.asarray(heights, dtype=float)

    def height(self, x) -> float:
        passed = np.flatnonzero(self.risers <= x)
        return 0.0 if not len(passed) else float(self.heights[passed[-1]])

    def free_landing(self, x) -> float:
        """x moved back off a riser's face: a foot cannot land within RADIUS before one."""
        for riser in self.risers:
            if riser - RADIUS < x < riser:
                return riser - RADIUS - 0.005
        return x


class _Walker:
    """Four feet trotting forward over a flight, diagonal pairs in turn, `stride` [m] a
    swing; each swing 60 ticks along a bump clearing the higher end by 5 cm (or, with a
    stub, into the riser's face first), then 30 ticks of four-foot stance."""

    def __init__(self, flight, *, stride=0.12, start_x=0.0):
        self.flight = flight
        self.stride = stride
        self.offset = np.zeros(3)  # the estimate's error, added to the feet
        x = [start_x + HIP_X, start_x + HIP_X, start_x - HIP_X, start_x - HIP_X]
        y = [-HIP_Y, HIP_Y, -HIP_Y, HIP_Y]
        self.feet = np.array([[xi, yi, flight.height(xi) + RADIUS] for xi, yi in zip(x, y)])
        self.state = si.initial_state(0.0, self.estimated(), RADIUS)

    def estimated(self):
        return self.feet + self.offset

    def tick(self, standing, touching):
        self.state = si.observe(self.state, self.estimated(), standing, touching, RADIUS, DT)

    def stand(self, ticks=30):
        for _ in range(ticks):
            self.tick(np.ones(4, bool), np.ones(4, bool))

    def swing(self, legs, *, stub_at=None, targets=None):
        start = self.feet[legs].copy()
        goal = start.copy()
        for i in range(len(legs)):
            x = start[i, 0] + self.stride if targets is None else targets[i]
            goal[i, 0] = self.flight.free_landing(x)
            goal[i, 2] = self.flight.height(goal[i, 0]) + RADIUS
        standing = np.ones(4, bool)
        standing[legs] = False
        if stub_at is not None:
            # The first leg hits the riser at stub_at low, touching it for 10 ticks.
            for _ in range(10):
                self.feet[legs[0]] = [stub_at - RADIUS, start[0, 1], start[0, 2] + 0.05]
                touching = standing.copy()
                touching[legs[0]] = True
                self.tick(standing, touching)
        for n in range(1, 61):
            phase = n / 60
            self.feet[legs] = start + phase * (goal - start)
            top = np.maximum(start[:, 2], goal[:, 2]) + 0.05
            self.feet[legs, 2] = (
                (1 - phase) * start[:, 2]
                + phase * goal[:, 2]
                + np.sin(np.pi * phase) * (top - np.minimum(start[:, 2], goal[:, 2]))
            )
            self.tick(standing, standing)
        self.feet[legs] = goal
        self.stand()

    def walk(self, steps):
        for step in range(steps):
            self.swing([0, 3] if step % 2 == 0 else [1, 2])

    def flight_read(self):
        return si.risers(
            self.state, prior_tread=PRIOR_TREAD, prior_tread_sigma=0.03, foot_radius=RADIUS
        )


def _regular(first=0.8, rise=0.15, tread=0.30, count=5):
    return _Flight(first + tread * np.arange(count), rise * (np.arange(count) + 1))


class TestRegularFlight(unittest.TestCase):
    def test_finds_each_riser_it_has_crossed(self):
        walker = _Walker(_regular())
        walker.walk(22)  # the front feet reach the third tread
        flight = walker.flight_read()
        self.assertGreaterEqual(flight.found, 3)
        truth = walker.flight.risers[: flight.found]
        assert_allclose(flight.stations[: flight.found], truth, atol=0.05)
        assert_allclose(
            flight.heights[: flight.found], 0.15 * np.arange(1, flight.found + 1), atol=0.01
        )
        self.assertAlmostEqual(flight.rise, 0.15, delta=0.01)
        self.assertAlmostEqual(flight.tread, 0.30, delta=0.03)

    def test_predicts_the_next_riser_from_the_tread_it_measured(self):
        walker = _Walker(_regular())
        walker.walk(22)
        flight = walker.flight_read()
        self.assertEqual(len(flight.stations), flight.found + 2)
        next_riser = walker.flight.risers[flight.found]
        self.assertAlmostEqual(flight.stations[flight.found], next_riser, delta=0.05)
        self.assertAlmostEqual(flight.heights[flight.found], 0.15 * (flight.found + 1), delta=0.015)
        self.assertGreater(flight.frontier, flight.stations[-1])

    def test_nothing_before_the_first_riser(self):
        walker = _Walker(_regular(first=1.5))
        walker.walk(12)
        flight = walker.flight_read()
        self.assertEqual(flight.found, 0)
        self.assertEqual(len(flight.stations), 0)
        # It knows as far as its front feet stood.
        self.assertAlmostEqual(flight.frontier, walker.feet[:2, 0].max() + RADIUS, delta=0.01)

    def test_the_flight_ends_on_the_top_landing(self):
        walker = _Walker(_regular(count=2))
        walker.walk(34)  # well onto the landing after the second riser
        flight = walker.flight_read()
        self.assertEqual(flight.found, 2)
        self.assertEqual(len(flight.stations), 2)  # nothing predicted


class TestIrregularFlight(unittest.TestCase):
    def test_each_rise_and_riser_measured_not_assumed(self):
        flight_truth = _Flight([0.8, 1.06, 1.38, 1.66], [0.13, 0.30, 0.45, 0.60])
        walker = _Walker(flight_truth)
        walker.walk(30)
        flight = walker.flight_read()
        self.assertGreaterEqual(flight.found, 3)
        found = flight.found
        assert_allclose(flight.heights[:found], flight_truth.heights[:found], atol=0.012)
        assert_allclose(flight.stations[:found], flight_truth.risers[:found], atol=0.05)


class TestDescendingFlight(unittest.TestCase):
    def test_drops_are_risers_with_negative_rise(self):
        walker = _Walker(_regular(rise=-0.15))
        walker.walk(22)
        flight = walker.flight_read()
        self.assertGreaterEqual(flight.found, 2)
        self.assertAlmostEqual(flight.rise, -0.15, delta=0.01)
        assert_allclose(
            flight.stations[: flight.found], walker.flight.risers[: flight.found], atol=0.05
        )


class TestEvidence(unittest.TestCase):
    def test_a_stub_bounds_the_riser_from_behind(self):
        truth = _regular()
        walker = _Walker(truth, start_x=0.45)
        walker.swing([0, 3], stub_at=0.8, targets=[0.92, 0.30])
        state = walker.state
        self.assertEqual(int(state[si.COUNT]), 1)
        # The stub (foot face at 0.8) is the lower bound; the landing at 0.92 the upper (a
        # foot's radius more: a ball on a nose's corner has its centre before the nose).
        self.assertAlmostEqual(state[si.LOWER][0], 0.8, delta=0.01)
        self.assertLessEqual(state[si.UPPER][0], 0.92 + RADIUS + 1e-9)

    def test_a_missed_riser_leaves_a_consistent_model(self):
        # A front foot steps from the ground straight onto the second tread.
        truth = _regular()
        walker = _Walker(truth, start_x=0.55)
        walker.swing([0, 3], targets=[1.15, 0.40])
        walker.walk(6)
        flight = walker.flight_read()
        self.assertGreaterEqual(flight.found, 1)
        # The levels it holds are the true ones at the feet.
        for foot in walker.feet:
            model = flight.height_at(np.array([foot[0]]))[0]
            self.assertLess(abs(model - truth.height(foot[0])), 0.16)
        self.assertTrue(np.all(np.diff(flight.stations) > 0))

    def test_it_reanchors_after_the_estimate_jumps(self):
        truth = _regular()
        walker = _Walker(truth)
        walker.walk(14)  # past the first riser
        walker.offset = np.array([0.06, 0.0, 0.03])  # a slip: the estimate jumps 6 cm
        walker.walk(16)
        flight = walker.flight_read()
        latest = flight.found - 1
        # The newest riser sits where the (shifted) feet say it is.
        self.assertAlmostEqual(flight.stations[latest], truth.risers[latest] + 0.06, delta=0.05)
        self.assertAlmostEqual(flight.heights[latest], truth.heights[latest] + 0.03, delta=0.015)


class TestFlightHeights(unittest.TestCase):
    def test_levels_and_ramps(self):
        flight = si.Flight(
            stations=np.array([1.0, 1.3]),
            half_widths=np.array([0.02, 0.04]),
            heights=np.array([0.15, 0.30]),
            found=1,
            frontier=1.6,
            ground=0.0,
            rise=0.15,
            tread=0.3,
        )
        assert_allclose(
            flight.height_at(np.array([0.5, 0.98, 1.0, 1.02, 1.2, 1.3, 1.5])),
            [0.0, 0.0, 0.075, 0.15, 0.15, 0.225, 0.30],
        )


if __name__ == "__main__":
    unittest.main()
