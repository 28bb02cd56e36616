"""The foot contact detector (paper 3.4): thresholds with hysteresis and debounce on the foot
force.

The detector is stepped on its own with a Simulator: the inputs of tick k are fixed, then
AdvanceTo((k + 1/2) * period) runs the update at k * period (and no other: stopping half a
period away from any event time keeps floating-point rounding of the event times from
moving an update across a stop), so the outputs read then are tick k's.
Legs FR, FL, RR, RL.
"""

import dataclasses
import unittest

import numpy as np
import numpy.testing as npt
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator

from quad_drake.common.timing import timing_summary
from quad_drake.estimation.contact_detector import ContactDetector, ContactDetectorParams

PERIOD = 0.002


def _params(**changes):
    return dataclasses.replace(ContactDetectorParams(), **changes)


def _run(dut, forces):
    """Steps `dut` through the rows of `forces` (ticks x 4); (contact, filtered) per tick."""
    forces = np.asarray(forces, dtype=float)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    dut.foot_forces_input.FixValue(context, forces[0])
    simulator.Initialize()
    contact, filtered = [], []
    for tick, row in enumerate(forces):
        dut.foot_forces_input.FixValue(context, row)
        simulator.AdvanceTo((tick + 0.5) * PERIOD)
        contact.append(dut.contact_output.Eval(context).copy())
        filtered.append(dut.contact_force_output.Eval(context).copy())
    return np.array(contact), np.array(filtered)


def _transitions(signal) -> int:
    return int(np.count_nonzero(np.diff(signal, axis=0)))


class TestContactDetectorParams(unittest.TestCase):
    def test_defaults_validate(self):
        params = ContactDetectorParams()
        params.validate()
        self.assertLess(params.off_threshold, params.on_threshold)

    def test_yaml(self):
        params = yaml_load_typed(
            schema=ContactDetectorParams,
            data="on_threshold: 30.0\ndebounce_off_ticks: 3\n",
            defaults=ContactDetectorParams(),
        )
        self.assertEqual(params.on_threshold, 30.0)
        self.assertEqual(params.debounce_off_ticks, 3)
        self.assertEqual(params.off_threshold, ContactDetectorParams().off_threshold)
        params.validate()

    def test_validate_names_the_key(self):
        cases = [
            ("on_threshold", dict(on_threshold=0.0)),
            ("on_threshold", dict(on_threshold=float("nan"))),
            ("off_threshold", dict(off_threshold=-1.0)),
            ("off_threshold", dict(off_threshold=25.0)),  # not below on_threshold
            ("off_threshold", dict(off_threshold=30.0)),
            ("debounce_on_ticks", dict(debounce_on_ticks=0)),
            ("debounce_on_ticks", dict(debounce_on_ticks=1.5)),
            ("debounce_off_ticks", dict(debounce_off_ticks=0)),
            ("debounce_off_ticks", dict(debounce_off_ticks=True)),
        ]
        for key, changes in cases:
            with self.subTest(key=key, changes=changes):
                with self.assertRaisesRegex(ValueError, rf"^controller\.contact\.{key}: "):
                    _params(**changes).validate()

    def test_constructor_validates(self):
        with self.assertRaisesRegex(ValueError, r"^controller\.contact\.off_threshold: "):
            ContactDetector(params=_params(off_threshold=40.0))


class TestContactDetectorForce(unittest.TestCase):
    def test_ports(self):
        dut = ContactDetector(params=ContactDetectorParams())
        self.assertEqual(dut.get_name(), "contact_detector")
        self.assertEqual(dut.num_input_ports(), 1)
        self.assertEqual(dut.foot_forces_input.size(), 4)
        self.assertIs(dut.GetInputPort("foot_forces"), dut.foot_forces_input)
        self.assertEqual(dut.num_output_ports(), 2)
        self.assertIs(dut.GetOutputPort("contact"), dut.contact_output)
        self.assertIs(dut.GetOutputPort("contact_force"), dut.contact_force_output)
        self.assertEqual(dut.contact_output.size(), 4)
        self.assertEqual(dut.contact_force_output.size(), 4)
        # State-derived outputs: no feedthrough, so no algebraic loop through the controller.
        self.assertFalse(dut.HasAnyDirectFeedthrough())

    def test_initialization_and_unit_values(self):
        dut = ContactDetector(params=ContactDetectorParams())
        context = dut.CreateDefaultContext()
        dut.foot_forces_input.FixValue(context, [0.0, 30.0, 24.9, 25.0])
        simulator = Simulator(dut, context)
        simulator.Initialize()
        npt.assert_array_equal(dut.contact_output.Eval(context), [0, 1, 0, 1])
        npt.assert_array_equal(dut.contact_force_output.Eval(context), [0.0, 30.0, 24.9, 25.0])

    def test_ramp_hysteresis(self):
        """Up then down, 0.5 N per tick, each leg scaled differently: on at the first tick
        with f >= on_threshold, held between the thresholds, off at the first with
        f <= off_threshold."""
        params = _params(debounce_on_ticks=1, debounce_off_ticks=1)
        dut = ContactDetector(params=params)
        ramp = np.concatenate([np.arange(0.0, 50.0, 0.5), np.arange(50.0, -0.1, -0.5)])
        forces = np.outer(ramp, [1.0, 0.8, 1.3, 0.6])
        contact, filtered = _run(dut, forces)
        npt.assert_array_equal(filtered, forces)  # no filter by default
        peak = int(np.argmax(ramp))
        for leg in range(4):
            f = forces[:, leg]
            expected_on = int(np.flatnonzero(f >= params.on_threshold)[0])
            expected_off = peak + int(np.flatnonzero(f[peak:] <= params.off_threshold)[0])
            expected = np.zeros(len(f))
            expected[expected_on:expected_off] = 1.0
            npt.assert_array_equal(contact[:, leg], expected, err_msg=f"leg {leg}")
            self.assertEqual(_transitions(contact[:, leg]), 2)
            # Hysteresis: still on while falling through on_threshold down to off_threshold.
            between = (
                (np.arange(len(f)) > peak) & (f < params.on_threshold) & (f > params.off_threshold)
            )
            self.assertTrue(np.any(between))
            npt.assert_array_equal(contact[between, leg], 1.0)

    def test_noise_does_not_chatter(self):
        """A slow ramp up and down with seeded noise (sigma 2 N): a single threshold would
        chatter at the crossings, the detector switches once each way."""
        rng = np.random.default_rng(7)
        params = ContactDetectorParams()
        ramp = np.concatenate([np.linspace(0.0, 45.0, 400), np.linspace(45.0, 0.0, 400)])
        forces = np.clip(ramp[:, None] + rng.normal(0.0, 2.0, (len(ramp), 4)), 0.0, None)
        contact, _ = _run(ContactDetector(params=params), forces)
        naive = forces >= params.on_threshold
        for leg in range(4):
            self.assertGreater(_transitions(naive[:, leg]), 4, "the noise is too small")
            self.assertEqual(_transitions(contact[:, leg]), 2, f"leg {leg}")
            self.assertEqual(contact[0, leg], 0.0)
            self.assertEqual(contact[399, leg], 1.0)
            self.assertEqual(contact[-1, leg], 0.0)

    def test_hovering_at_on_threshold_switches_once(self):
        rng = np.random.default_rng(11)
        params = ContactDetectorParams()
        forces = params.on_threshold + rng.normal(0.0, 3.0, (500, 4))
        forces[0] = 0.0  # starts off
        contact, _ = _run(ContactDetector(params=params), forces)
        for leg in range(4):
            self.assertEqual(_transitions(contact[:, leg]), 1, f"leg {leg}")
            self.assertEqual(contact[-1, leg], 1.0)

    def test_debounce(self):
        params = _params(debounce_on_ticks=3, debounce_off_ticks=2)
        high, mid, low = 40.0, 15.0, 0.0
        # FR: spikes of 1 and 2 ticks (ignored), then 3 ticks (on at the third).
        # FL: an interrupted run above on_threshold restarts the count.
        # RR: on, then a 1-tick dropout (ignored), then 2 ticks below (off at the second).
        # RL: always above (on from the initial reading, no debounce at start).
        sequences = [
            [low, high, low, high, high, low, high, high, high, high, high, high],
            [low, high, high, mid, high, high, mid, high, high, high, high, high],
            [low, high, high, high, high, low, high, high, low, low, high, high],
            [high] * 12,
        ]
        expected = np.array(
            [
                [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1],
                [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1],
                [0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0],
                [1] * 12,
            ],
            dtype=float,
        )
        contact, _ = _run(ContactDetector(params=params), np.array(sequences).T)
        npt.assert_array_equal(contact.T, expected)

    def test_state_lives_in_the_context(self):
        dut = ContactDetector(params=ContactDetectorParams())
        first = _run(dut, np.full((5, 4), 40.0))[0]
        second = _run(dut, np.zeros((5, 4)))[0]
        npt.assert_array_equal(first, 1.0)
        npt.assert_array_equal(second, 0.0)
        context = dut.CreateDefaultContext()
        dut.foot_forces_input.FixValue(context, np.full(4, 40.0))
        state = context.get_discrete_state()
        next_state = dut.EvalUniquePeriodicDiscreteUpdate(context)
        npt.assert_array_equal(next_state.get_vector(0).get_value(), 1.0)
        npt.assert_array_equal(state.get_vector(0).get_value(), 0.0)  # context untouched
        self.assertIn("contact_detector", timing_summary())


if __name__ == "__main__":
    unittest.main()
