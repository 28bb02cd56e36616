"""Early contact in the gait scheduler (paper 3.5, eq. 9).

The scheduler is stepped alone with a Simulator and a scripted foot sensor fixed on its
detected_contact input. Row n of a record is read after AdvanceTo((n + 1) * period), with the
sensor value for tick n fixed just before it, so it describes the scheduler's update at tick
n (time n * period), which read that sensor value. Legs FR, FL, RR, RL.

Most tests run a trot with a 0.4 s cycle (swing 0.2 s = 100 ticks, one tick = 0.005 of the
cycle) starting at 0.1 s (tick 50, phase 0): FR (offset 0, fraction 0.5) swings from tick 150
(phase 0.5) to its touchdown at tick 250 (phase 1), stands until its lift-off at tick 350
(phase 1.5) and swings again until tick 450. 70 % of its first swing is tick 220 (phase 0.85).
"""

import dataclasses
import unittest

import numpy as np
import numpy.testing as npt
from pydrake.systems.analysis import Simulator

from quad_drake.gait.gait_scheduler import GaitScheduler, GaitSchedulerParams
from quad_drake.gait.gaits import GAIT_NAMES, early_contact_segment, gait_named

FR, FL, RR, RL = range(4)
PERIOD = 0.002
EPS = 1e-9
STEPS, STRIDE = 10, 15  # contact table rows, and mpc_dt (0.03 s) in ticks

# The 0.4 s trot's ticks (module docstring).
CYCLE = 0.4
START = 0.1
SWING_START, TOUCHDOWN, LIFTOFF, NEXT_TOUCHDOWN = 150, 250, 350, 450
EARLY = 220  # 70 % of FR's first swing


@dataclasses.dataclass
class Record:
    """Per tick (rows): the outputs and the scheduler's state views."""

    contact: np.ndarray
    swing_progress: np.ndarray
    stance_progress: np.ndarray
    swing_duration: np.ndarray
    stance_duration: np.ndarray
    contact_table: np.ndarray
    phase: np.ndarray
    active: np.ndarray
    offsets: np.ndarray
    fractions: np.ndarray
    early: np.ndarray


_OUTPUTS = (
    "contact",
    "swing_progress",
    "stance_progress",
    "swing_duration",
    "stance_duration",
    "contact_table",
)


def _scheduler(
    *,
    early_contact=True,
    gait="trot",
    cycle_duration=CYCLE,
    start_time=START,
    gaits=None,
    late_contact=False,
    **params,
):
    return GaitScheduler(
        params=GaitSchedulerParams(
            gait=gait, cycle_duration=cycle_duration, start_time=start_time, period=PERIOD, **params
        ),
        gaits=gaits,
        early_contact=early_contact,
        late_contact=late_contact,
    )


def _simulate(dut, ticks, sensor=None, commands=None, reference=None, gate=None):
    """Runs ticks 0 .. ticks - 1. sensor(n) -> 4 values (or None: detected_contact left
    unconnected) fixed for tick n; commands: {tick: gait index} fixed from that tick on;
    reference(n) -> 12 values fixed on swing_reference for tick n (None: unconnected);
    gate(n) -> 4 values fixed on touchdown_gate for tick n (None: unconnected)."""
    commands = dict(commands or {})
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    if 0 in commands:
        dut.gait_command_input.FixValue(context, [commands[0]])
    simulator.Initialize()
    rows = {field.name: [] for field in dataclasses.fields(Record)}
    for n in range(ticks):
        if sensor is not None:
            dut.detected_contact_input.FixValue(context, np.asarray(sensor(n), dtype=float))
        if reference is not None:
            dut.swing_reference_input.FixValue(context, np.asarray(reference(n), dtype=float))
        if gate is not None:
            dut.touchdown_gate_input.FixValue(context, np.asarray(gate(n), dtype=float))
        if n in commands:
            dut.gait_command_input.FixValue(context, [commands[n]])
        simulator.AdvanceTo((n + 1) * PERIOD)
        for key in _OUTPUTS:
            rows[key].append(dut.GetOutputPort(key).Eval(context).copy())
        rows["phase"].append(dut.phase(context))
        rows["active"].append(dut.active_gait_index(context))
        rows["offsets"].append(dut.stance_offsets(context))
        rows["fractions"].append(dut.stance_fractions(context))
        rows["early"].append(dut.early_contact_legs(context))
    return Record(**{key: np.array(value) for key, value in rows.items()})


def _pulse(leg, first, stop, base=None):
    """A sensor: `leg` detects contact at ticks first .. stop - 1; the other legs (and `leg`
    outside the pulse) report base(n) (default no contact)."""

    def sensor(n):
        values = np.zeros(4) if base is None else np.array(base(n), dtype=float)
        if first <= n < stop:
            values[leg] = 1.0
        return values

    return sensor


def _assert_records_equal(test, a, b, rows=slice(None), legs=slice(None)):
    for key in _OUTPUTS[:-1] + ("offsets", "fractions", "early"):
        npt.assert_array_equal(
            getattr(a, key)[rows, legs], getattr(b, key)[rows, legs], err_msg=key
        )
    table_a = a.contact_table.reshape(len(a.contact), STEPS, 4)
    table_b = b.contact_table.reshape(len(b.contact), STEPS, 4)
    npt.assert_array_equal(
        table_a[rows][..., legs], table_b[rows][..., legs], err_msg="contact_table"
    )


def _assert_tables_predict(test, record, first, stop):
    """Every contact table made at ticks first .. stop - 1 equals the contacts that followed
    (row k = the contact STRIDE * k ticks later); row 0 of every table equals contact."""
    tables = record.contact_table.reshape(len(record.contact), STEPS, 4)
    npt.assert_array_equal(tables[:, 0, :], record.contact)
    test.assertLessEqual(stop + STRIDE * (STEPS - 1), len(record.contact))
    for n in range(first, stop):
        npt.assert_array_equal(
            tables[n], record.contact[n : n + STRIDE * STEPS : STRIDE], err_msg=f"table of tick {n}"
        )


class TestEarlyContactSegment(unittest.TestCase):
    """gaits.early_contact_segment: eq. 9 on its own."""

    def test_trot_leg_at_70_percent(self):
        # FR of the trot (sigma 0, phi 0.5) touching down at phase 0.85 (70 % of its swing).
        offset, fraction, delta = early_contact_segment(0.85, 0.0, 0.5)
        self.assertAlmostEqual(float(delta), 0.15, delta=EPS)  # sigma_gait - sigma_feedback
        self.assertAlmostEqual(float(offset), 0.85, delta=EPS)  # sigma - dp (mod 1) = now
        self.assertAlmostEqual(float(fraction), 0.65, delta=EPS)  # phi + dp
        # The lift-off sigma' + phi' is the gait's sigma + phi.
        self.assertAlmostEqual(float(np.mod(offset + fraction, 1.0)), 0.5, delta=EPS)

    def test_vectorised_over_legs(self):
        walk = gait_named("walk")  # offsets 0.25, 0.75, 0, 0.5; fractions 0.75
        phase = 0.2  # RL (swing 0.25 .. 0.5 of its cycle u) is not in swing; the others
        offsets, fractions, delta = early_contact_segment(
            phase, walk.stance_offsets, walk.stance_fractions
        )
        npt.assert_allclose(delta, np.mod(np.array(walk.stance_offsets) - phase, 1.0))
        npt.assert_allclose(offsets, phase, atol=EPS)
        npt.assert_allclose(fractions, np.array(walk.stance_fractions) + delta)
        npt.assert_allclose(
            np.mod(offsets + fractions, 1.0),
            np.mod(np.add(walk.stance_offsets, walk.stance_fractions), 1.0),
            atol=EPS,
        )
        self.assertTrue(np.all((offsets >= 0) & (offsets < 1)))


class TestEarlyContact(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # The time-based schedule: detected_contact unconnected, early contact off.
        cls.baseline = _simulate(_scheduler(early_contact=False), 480)

    def test_ports_and_defaults(self):
        dut = _scheduler()
        self.assertEqual(dut.detected_contact_input.get_name(), "detected_contact")
        self.assertEqual(dut.detected_contact_input.size(), 4)
        self.assertIs(dut.GetInputPort("detected_contact"), dut.detected_contact_input)
        self.assertTrue(dut.early_contact)
        self.assertFalse(GaitScheduler(params=GaitSchedulerParams()).early_contact)
        self.assertEqual(GaitSchedulerParams().early_contact_min_progress, 0.5)
        # The sensor is read by the update only: no algebraic loop through the scheduler.
        port = dut.detected_contact_input.get_index()
        for output in range(dut.num_output_ports()):
            self.assertFalse(
                dut.HasDirectFeedthrough(port, output), dut.get_output_port(output).get_name()
            )

    def test_baseline_ticks(self):
        """The schedule the other tests script against (module docstring)."""
        base = self.baseline
        self.assertEqual(base.contact[SWING_START - 1, FR], 1.0)
        npt.assert_array_equal(base.contact[SWING_START:TOUCHDOWN, FR], 0.0)
        npt.assert_array_equal(base.contact[TOUCHDOWN:LIFTOFF, FR], 1.0)
        npt.assert_array_equal(base.contact[LIFTOFF:NEXT_TOUCHDOWN, FR], 0.0)
        self.assertAlmostEqual(base.swing_progress[EARLY, FR], 0.7, delta=EPS)

    def test_eq9_at_70_percent_of_trot_swing(self):
        # The foot hits an obstacle at 70 % of its swing; the sensor says contact from then
        # until the leg lifts off at its scheduled time.
        record = _simulate(_scheduler(), 480, _pulse(FR, EARLY, LIFTOFF))
        base = self.baseline
        gait = gait_named("trot", CYCLE)
        # Nothing changes before the touchdown.
        _assert_records_equal(self, record, base, rows=slice(0, EARLY))
        # Eq. 9 in the state: dp = sigma_gait - sigma_feedback = (0 - 0.85) mod 1 = 0.15,
        # sigma' = sigma - dp = 0.85 (mod 1), phi' = phi + dp = 0.65.
        delta_p = np.mod(gait.stance_offsets[FR] - base.phase[EARLY], 1.0)
        self.assertAlmostEqual(delta_p, 0.15, delta=EPS)
        self.assertAlmostEqual(record.offsets[EARLY, FR], 0.85, delta=EPS)
        self.assertAlmostEqual(record.fractions[EARLY, FR], 0.65, delta=EPS)
        during = slice(EARLY, LIFTOFF)
        npt.assert_allclose(record.offsets[during, FR], 0.85, atol=EPS)
        npt.assert_allclose(record.fractions[during, FR], 0.65, atol=EPS)
        npt.assert_array_equal(record.early[during, FR], True)
        # The leg is in stance from that tick, over the lengthened segment (130 ticks).
        npt.assert_array_equal(record.contact[during, FR], 1.0)
        npt.assert_array_equal(record.swing_progress[during, FR], 0.0)
        npt.assert_allclose(
            record.stance_progress[during, FR],
            np.arange(LIFTOFF - EARLY) / (LIFTOFF - EARLY),
            atol=1e-9,
        )
        # Its lift-off time is unchanged; from it on the gait's values are back and every
        # output is the baseline's.
        self.assertEqual(record.contact[LIFTOFF, FR], 0.0)
        npt.assert_array_equal(record.early[LIFTOFF:], False)
        npt.assert_array_equal(
            record.offsets[LIFTOFF:],
            np.broadcast_to(gait.stance_offsets, record.offsets[LIFTOFF:].shape),
        )
        npt.assert_array_equal(
            record.fractions[LIFTOFF:],
            np.broadcast_to(gait.stance_fractions, record.fractions[LIFTOFF:].shape),
        )
        for key in ("contact", "stance_progress", "swing_duration", "stance_duration"):
            npt.assert_array_equal(
                getattr(record, key)[LIFTOFF:], getattr(base, key)[LIFTOFF:], err_msg=key
            )
        npt.assert_allclose(
            record.swing_progress[LIFTOFF:], base.swing_progress[LIFTOFF:], atol=1e-12
        )
        # The durations stay the gait's throughout.
        npt.assert_array_equal(record.swing_duration, base.swing_duration)
        npt.assert_array_equal(record.stance_duration, base.stance_duration)

    def test_contact_while_reference_rises_is_no_touchdown(self):
        # FR meets a riser at 70 % of its swing while its swing reference still rises (a
        # stumble restart): no touchdown; it touches down when the reference descends.
        def reference(rising_until):
            def heights(n):
                values = np.zeros(12)
                values[3 * FR + 2] = 0.001 * n if n < rising_until else -0.001 * n
                return values

            return heights

        sensor = _pulse(FR, EARLY, LIFTOFF)
        rising = _simulate(_scheduler(), 300, sensor, reference=reference(EARLY + 10))
        npt.assert_array_equal(rising.contact[EARLY : EARLY + 10, FR], 0.0)
        npt.assert_array_equal(rising.early[EARLY : EARLY + 10, FR], False)
        npt.assert_array_equal(rising.contact[EARLY + 10 : LIFTOFF - 50, FR], 1.0)
        self.assertTrue(rising.early[EARLY + 10, FR])
        # Descending all along: eq. 9 at the contact tick, as without the input.
        descending = _simulate(_scheduler(), 300, sensor, reference=reference(0))
        plain = _simulate(_scheduler(), 300, sensor)
        _assert_records_equal(self, descending, plain)

    def test_contact_the_gate_refuses_is_no_touchdown(self):
        # FR's foot is caught on a step's nose at 70 % of its swing (the footstep planner's
        # touchdown_gate 0 for 10 ticks: the map's ground is far below it); it touches down
        # when the gate opens (the foot has found the tread), eq. 9 from that tick.
        def gate(n):
            return [0.0 if EARLY <= n < EARLY + 10 else 1.0, 1.0, 1.0, 1.0]

        sensor = _pulse(FR, EARLY, LIFTOFF)
        gated = _simulate(_scheduler(), 300, sensor, gate=gate)
        npt.assert_array_equal(gated.contact[EARLY : EARLY + 10, FR], 0.0)
        npt.assert_array_equal(gated.early[EARLY : EARLY + 10, FR], False)
        self.assertTrue(gated.early[EARLY + 10, FR])
        npt.assert_array_equal(gated.contact[EARLY + 10 : LIFTOFF - 50, FR], 1.0)
        # Open all along: as without the input.
        _assert_records_equal(
            self,
            _simulate(_scheduler(), 300, sensor, gate=lambda n: [1] * 4),
            _simulate(_scheduler(), 300, sensor),
        )

    def test_early_in_swing_is_ignored(self):
        # The foot still on the ground after lift-off (and until 49 % of the swing).
        ignored = _simulate(_scheduler(), 480, _pulse(FR, SWING_START, 199))
        self.assertLess(self.baseline.swing_progress[198, FR], 0.5)
        _assert_records_equal(self, ignored, self.baseline)
        # A higher minimum ignores the 70 % contact too.
        strict = _simulate(
            _scheduler(early_contact_min_progress=0.8), 480, _pulse(FR, EARLY, EARLY + 5)
        )
        _assert_records_equal(self, strict, self.baseline)

    def test_threshold_tick(self):
        # Contact detected from lift-off on: the swing ends at the first tick at which its
        # swing_progress reaches the minimum, not before.
        record = _simulate(_scheduler(), 480, _pulse(FR, SWING_START, LIFTOFF))
        base = self.baseline
        swing = slice(SWING_START, TOUCHDOWN)
        first = SWING_START + int(np.argmax(base.swing_progress[swing, FR] >= 0.5))
        self.assertIn(first, (199, 200, 201))
        _assert_records_equal(self, record, base, rows=slice(0, first))
        npt.assert_array_equal(record.contact[first:LIFTOFF, FR], 1.0)
        self.assertAlmostEqual(
            record.fractions[first, FR], 0.5 + np.mod(-base.phase[first], 1.0), delta=EPS
        )
        npt.assert_array_equal(record.contact[LIFTOFF:], base.contact[LIFTOFF:])

    def test_other_legs_unaffected(self):
        base = self.baseline
        # The other feet's sensors agree with the plan (contact in their stances); RL (FR's
        # diagonal partner) swings on to its scheduled touchdown.
        sensor = _pulse(FR, EARLY, LIFTOFF, base=lambda n: base.contact[n])
        record = _simulate(_scheduler(), 480, sensor)
        others = [FL, RR, RL]
        _assert_records_equal(self, record, base, legs=others)
        npt.assert_array_equal(record.contact[EARLY:TOUCHDOWN, RL], 0.0)
        # A second early touchdown (RL at 90 %) changes RL alone, by its own dp.
        rl_early = SWING_START + 90
        both = _simulate(
            _scheduler(), 480, _pulse(RL, rl_early, LIFTOFF, base=_pulse(FR, EARLY, LIFTOFF))
        )
        _assert_records_equal(self, both, record, legs=[FR, FL, RR])
        self.assertAlmostEqual(both.offsets[rl_early, RL], 0.95, delta=EPS)
        self.assertAlmostEqual(both.fractions[rl_early, RL], 0.55, delta=EPS)
        npt.assert_array_equal(both.contact[rl_early:LIFTOFF, RL], 1.0)
        npt.assert_array_equal(both.contact[LIFTOFF:], base.contact[LIFTOFF:])

    def test_disabled_ignores_detected_contact(self):
        sensor = _pulse(FR, EARLY, LIFTOFF)
        record = _simulate(_scheduler(early_contact=False), 480, sensor)
        _assert_records_equal(self, record, self.baseline)
        # Enabled but unconnected: the time-based schedule as well.
        unconnected = _simulate(_scheduler(early_contact=True), 480, sensor=None)
        _assert_records_equal(self, unconnected, self.baseline)

    def test_contact_table_after_early_touchdown(self):
        record = _simulate(_scheduler(), 600, _pulse(FR, EARLY, LIFTOFF))
        # Row 0 is contact at every tick; every table made at or after the touchdown (it
        # cannot foresee it before) predicts the contacts that followed, the restoration at
        # lift-off included.
        _assert_tables_predict(self, record, EARLY, 600 - STRIDE * (STEPS - 1))
        # The table of the touchdown tick: FR in stance until its lift-off (tick 350: rows
        # 0 .. 8 are ticks 220 .. 340, row 9 is tick 355).
        table = record.contact_table[EARLY].reshape(STEPS, 4)
        npt.assert_array_equal(table[:, FR], [1] * 9 + [0])
        # The baseline table of that tick had FR in swing until tick 250 (rows 0, 1).
        base_table = self.baseline.contact_table[EARLY].reshape(STEPS, 4)
        npt.assert_array_equal(base_table[:, FR], [0, 0] + [1] * 7 + [0])

    def test_late_contact_unchanged(self):
        # The foot finds no ground (a hole, a step down): the sensor never says contact.
        # Without late_contact the leg planned in stance stays in stance (reaching down is
        # then the leg controllers' job); the schedule is exactly the time-based one.
        record = _simulate(_scheduler(), 480, lambda n: np.zeros(4))
        _assert_records_equal(self, record, self.baseline)
        npt.assert_array_equal(record.contact[TOUCHDOWN:LIFTOFF, FR], 1.0)
        # Likewise when a foot loses contact mid-stance after an early touchdown: the stance
        # lasts until the scheduled lift-off.
        lost = _simulate(_scheduler(), 480, _pulse(FR, EARLY, EARLY + 3))
        npt.assert_array_equal(lost.contact[EARLY:LIFTOFF, FR], 1.0)
        npt.assert_array_equal(lost.contact[LIFTOFF:], self.baseline.contact[LIFTOFF:])

    def test_every_gait(self):
        for name in GAIT_NAMES:
            if name == "stand":
                continue
            with self.subTest(gait=name):
                gait = gait_named(name)
                cycle_ticks = int(round(gait.cycle_duration / PERIOD))
                ticks = 50 + 3 * cycle_ticks + STRIDE * STEPS
                base = _simulate(
                    _scheduler(gait=name, cycle_duration=gait.cycle_duration, early_contact=False),
                    ticks,
                )
                # FR's first full swing after the start (past the first cycle).
                swinging = base.contact[:, FR] < 0.5
                lift = (
                    50
                    + cycle_ticks
                    + int(
                        np.argmax(swinging[50 + cycle_ticks :] & ~swinging[49 + cycle_ticks : -1])
                    )
                )
                touch = lift + int(np.argmax(~swinging[lift:]))
                next_lift = touch + int(np.argmax(swinging[touch:]))
                early = lift + int(round(0.7 * (touch - lift)))
                record = _simulate(
                    _scheduler(gait=name, cycle_duration=gait.cycle_duration),
                    ticks,
                    _pulse(FR, early, next_lift),
                )
                _assert_records_equal(self, record, base, rows=slice(0, early))
                npt.assert_array_equal(record.contact[early:next_lift, FR], 1.0)
                npt.assert_array_equal(
                    record.contact[:, [FL, RR, RL]], base.contact[:, [FL, RR, RL]]
                )
                npt.assert_array_equal(record.contact[next_lift:], base.contact[next_lift:])
                # Eq. 9's lift-off is the gait's.
                npt.assert_allclose(
                    np.mod(record.offsets[early, FR] + record.fractions[early, FR], 1.0),
                    np.mod(gait.stance_offsets[FR] + gait.stance_fractions[FR], 1.0),
                    atol=EPS,
                )
                npt.assert_array_equal(record.offsets[next_lift:, FR], gait.stance_offsets[FR])
                _assert_tables_predict(self, record, early, ticks - STRIDE * (STEPS - 1))

    def test_gait_switch_during_early_stance(self):
        # trot -> walk commanded right after FR's early touchdown: the switch (at the trot's
        # next touchdown, tick 250, when RL lands) replaces eq. 9's values by the walk's,
        # which lifts FR off there (its sensor then stops saying contact); no swing is cut.
        gaits = [gait_named("trot", CYCLE), gait_named("walk")]
        dut = _scheduler(gaits=gaits)
        record = _simulate(dut, 900, _pulse(FR, EARLY, TOUCHDOWN), commands={0: 0, EARLY + 1: 1})
        switch = int(np.argmax(record.active == 1))
        self.assertEqual(switch, TOUCHDOWN)
        npt.assert_array_equal(record.early[EARLY:switch, FR], True)
        npt.assert_array_equal(record.early[switch:], False)
        npt.assert_array_equal(record.contact[EARLY:switch, FR], 1.0)
        walk = gaits[1]
        npt.assert_array_equal(
            record.offsets[switch:],
            np.broadcast_to(walk.stance_offsets, record.offsets[switch:].shape),
        )
        npt.assert_array_equal(
            record.fractions[switch:],
            np.broadcast_to(walk.stance_fractions, record.fractions[switch:].shape),
        )
        # No swing interrupted or restarted except FR's early touchdown.
        contact = record.contact > 0.5
        for n in range(1, len(contact)):
            for leg in range(4):
                if not contact[n - 1, leg] and not contact[n, leg]:
                    self.assertGreater(
                        record.swing_progress[n, leg],
                        record.swing_progress[n - 1, leg],
                        f"{n} {leg}",
                    )
                elif not contact[n - 1, leg] and not (n == EARLY and leg == FR):
                    self.assertGreater(record.swing_progress[n - 1, leg], 0.97, f"{n} {leg}")
        _assert_tables_predict(self, record, EARLY + 1, 900 - STRIDE * (STEPS - 1))


if __name__ == "__main__":
    unittest.main()


class TestLateContact(unittest.TestCase):
    """Paper 3.5, the opposite case: planned in stance, no contact -> reach down."""

    @classmethod
    def setUpClass(cls):
        cls.baseline = _simulate(_scheduler(early_contact=False), 480)

    def test_reaches_until_the_sensor_finds_ground(self):
        base = self.baseline
        # The other feet's sensors agree with the plan; FR finds no ground at its touchdown
        # (a step down) until 40 ticks later.
        found = TOUCHDOWN + 40
        sensor = _pulse(FR, found, LIFTOFF, base=lambda n: base.contact[n] * [0, 1, 1, 1])
        record = _simulate(_scheduler(late_contact=True), 480, sensor)
        # Reaching starts once the stance is late_contact_min_progress (0.2 of its 100
        # ticks) old: contact 0 and swing_progress exactly 1 (no force planned).
        start = TOUCHDOWN + 20
        npt.assert_array_equal(record.contact[TOUCHDOWN:start, FR], 1.0)
        npt.assert_array_equal(record.contact[start:found, FR], 0.0)
        npt.assert_array_equal(record.swing_progress[start:found, FR], 1.0)
        tables = record.contact_table.reshape(len(record.contact), STEPS, 4)
        npt.assert_array_equal(tables[start:found, 0, FR], 0.0)
        # ... and the rows after expect the ground (the MPC replans when it comes).
        npt.assert_array_equal(tables[start, 1:4, FR], 1.0)
        # Found: stance again until the scheduled lift-off; then the time-based schedule
        # (until the next stance, which, its sensor silent again, reaches again).
        npt.assert_array_equal(record.contact[found:LIFTOFF, FR], 1.0)
        later = slice(LIFTOFF, NEXT_TOUCHDOWN + 20)
        npt.assert_array_equal(record.contact[later], base.contact[later])
        npt.assert_array_equal(record.contact[NEXT_TOUCHDOWN + 20 :, FR], 0.0)
        # The other legs never notice.
        npt.assert_array_equal(record.contact[:, [FL, RR, RL]], base.contact[:, [FL, RR, RL]])

    def test_off_by_default_and_grace_period(self):
        base = self.baseline
        sensor = _pulse(FR, 0, 0, base=lambda n: base.contact[n] * [0, 1, 1, 1])
        record = _simulate(_scheduler(), 480, sensor)  # early contact only
        npt.assert_array_equal(record.contact[TOUCHDOWN:LIFTOFF, FR], 1.0)
        # A contact found within the grace period never starts reaching.
        quick = _simulate(
            _scheduler(late_contact=True),
            480,
            _pulse(FR, TOUCHDOWN + 10, LIFTOFF, base=lambda n: base.contact[n] * [0, 1, 1, 1]),
        )
        npt.assert_array_equal(quick.contact[TOUCHDOWN:LIFTOFF, FR], 1.0)


class TestLiftoffWait(unittest.TestCase):
    """Ours (schedule.liftoff_max_wait): at FR's touchdown (tick 250) its sensor finds no
    ground (a step down); FL and RR, due to lift off then, stay in stance until it does,
    for at most 50 ticks (0.1 s), and their swings still end on time at tick 350."""

    WAIT = 0.1

    def _record(self, found, wait=WAIT):
        """FR's sensor finds ground at tick `found`; every other sensor is on while its
        foot stands: RL as planned, FL and RR until they lift off (at `found`, or at the
        bound)."""
        released = TOUCHDOWN if wait == 0 else min(found, TOUCHDOWN + 50)

        def sensor(n):
            standing = n < START / PERIOD
            values = np.zeros(4)
            values[FR] = standing or n < SWING_START or found <= n < LIFTOFF or NEXT_TOUCHDOWN <= n
            values[RL] = (
                standing or n < SWING_START or TOUCHDOWN <= n < LIFTOFF or NEXT_TOUCHDOWN <= n
            )
            values[[FL, RR]] = standing or SWING_START <= n < released or LIFTOFF <= n
            return values

        return _simulate(_scheduler(late_contact=True, liftoff_max_wait=wait), 480, sensor)

    def test_waits_for_the_touchdown_then_swings_in_the_time_left(self):
        found = TOUCHDOWN + 40
        record = self._record(found)
        for leg in (FL, RR):
            npt.assert_array_equal(record.contact[SWING_START:found, leg], 1.0)
            npt.assert_array_equal(record.contact[found:LIFTOFF, leg], 0.0)
            swing = record.swing_progress[found:LIFTOFF, leg]
            self.assertLess(swing[0], 0.02)
            # 60 ticks for what was a 100-tick swing: it still ends at the gait's touchdown.
            npt.assert_allclose(np.diff(swing), 1.0 / 60, rtol=0.02)
            npt.assert_array_equal(record.contact[LIFTOFF:NEXT_TOUCHDOWN, leg], 1.0)
            self.assertEqual(record.contact[NEXT_TOUCHDOWN, leg], 0.0)
            # Back to the gait's fraction at that touchdown.
            npt.assert_allclose(record.fractions[LIFTOFF:, leg], 0.5)
        # FR reaches meanwhile (0.2 of its stance on), and stands once it finds ground.
        npt.assert_array_equal(record.contact[TOUCHDOWN + 20 : found, FR], 0.0)
        npt.assert_array_equal(record.contact[found:LIFTOFF, FR], 1.0)
        # After the wait the tables predict the contacts that follow.
        _assert_tables_predict(self, record, found, found + 20)

    def test_waits_no_longer_than_the_bound(self):
        record = self._record(found=LIFTOFF)  # FR never finds ground
        for leg in (FL, RR):
            npt.assert_array_equal(record.contact[SWING_START : TOUCHDOWN + 50, leg], 1.0)
            npt.assert_array_equal(record.contact[TOUCHDOWN + 51 : LIFTOFF, leg], 0.0)
            npt.assert_array_equal(record.contact[LIFTOFF:NEXT_TOUCHDOWN, leg], 1.0)

    def test_off_lifts_off_on_schedule(self):
        record = self._record(found=TOUCHDOWN + 40, wait=0.0)
        for leg in (FL, RR):
            npt.assert_array_equal(record.contact[SWING_START:TOUCHDOWN, leg], 1.0)
            npt.assert_array_equal(record.contact[TOUCHDOWN:LIFTOFF, leg], 0.0)

    def test_negative_wait_is_refused(self):
        with self.assertRaisesRegex(ValueError, "liftoff_max_wait"):
            _scheduler(late_contact=True, liftoff_max_wait=-0.1)
