"""The gait library and the gait scheduler (paper 3.5).

The scheduler is stepped on its own with a Simulator. After AdvanceTo(n * period) its
outputs describe the update at tick n - 1 (Drake runs a tick's update at the start of the
step that leaves it); every comparison below reads outputs the same way, so the lag cancels.
Legs FR, FL, RR, RL.
"""

import dataclasses
import itertools
import unittest

import numpy as np
import numpy.testing as npt
from pydrake.systems.analysis import Simulator

from quad_drake.gait.gait_scheduler import GaitScheduler, GaitSchedulerParams
from quad_drake.gait.gaits import GAIT_NAMES, Gait, gait_named

FR, FL, RR, RL = range(4)
PERIOD = 0.002
EPS = 1e-9


@dataclasses.dataclass
class Record:
    """Outputs per tick (rows) as read after each AdvanceTo."""

    times: np.ndarray
    contact: np.ndarray
    swing_progress: np.ndarray
    stance_progress: np.ndarray
    swing_duration: np.ndarray
    stance_duration: np.ndarray
    contact_table: np.ndarray
    phase: np.ndarray
    active: np.ndarray


def _simulate(dut, duration, commands=None):
    """Steps `dut` tick by tick to `duration`; commands: {tick: gait index} fixed on the
    gait_command input right after that tick's outputs are read (None: unconnected)."""
    commands = dict(commands or {})
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    if 0 in commands:
        dut.gait_command_input.FixValue(context, [commands.pop(0)])
    simulator.Initialize()
    rows = {
        key: []
        for key in (
            "contact",
            "swing_progress",
            "stance_progress",
            "swing_duration",
            "stance_duration",
            "contact_table",
        )
    }
    times, phases, active = [], [], []
    for tick in range(int(round(duration / PERIOD)) + 1):
        simulator.AdvanceTo(tick * PERIOD)
        times.append(tick * PERIOD)
        for key in rows:
            rows[key].append(dut.GetOutputPort(key).Eval(context).copy())
        phases.append(dut.phase(context))
        active.append(dut.active_gait_index(context))
        if tick in commands:
            dut.gait_command_input.FixValue(context, [commands[tick]])
    return Record(
        times=np.array(times),
        phase=np.array(phases),
        active=np.array(active),
        **{key: np.array(value) for key, value in rows.items()},
    )


def _scheduler(gait="trot", cycle_duration=None, start_time=0.1, gaits=None):
    if cycle_duration is None:
        cycle_duration = gait_named(gait).cycle_duration
    params = GaitSchedulerParams(
        gait=gait, cycle_duration=cycle_duration, start_time=start_time, period=PERIOD
    )
    return GaitScheduler(params=params, gaits=gaits)


def _circular_distance(a, b):
    return np.abs(np.mod(np.asarray(a) - b + 0.5, 1.0) - 0.5)


class TestGaitLibrary(unittest.TestCase):
    def test_names_and_validity(self):
        self.assertEqual(
            set(GAIT_NAMES), {"stand", "trot", "walking_trot", "pace", "bound", "walk"}
        )
        for name in GAIT_NAMES:
            gait = gait_named(name)
            gait.validate()
            self.assertEqual(gait.name, name)
        self.assertEqual(gait_named("trot").cycle_duration, 0.3)
        self.assertEqual(gait_named("trot", cycle_duration=0.5).cycle_duration, 0.5)

    def test_unknown_name(self):
        with self.assertRaisesRegex(ValueError, "controller.gait"):
            gait_named("gallop")

    def test_invalid_gait(self):
        with self.assertRaisesRegex(ValueError, "cycle_duration"):
            gait_named("trot", cycle_duration=0.0)
        with self.assertRaisesRegex(ValueError, "stance_fractions"):
            Gait(
                name="x",
                cycle_duration=0.3,
                stance_offsets=[0, 0, 0, 0],
                stance_fractions=[0.5, 0.5, 0.0, 0.5],
            ).validate()

    def test_patterns(self):
        trot = gait_named("trot")
        npt.assert_equal(trot.stance_offsets, [0.0, 0.5, 0.5, 0.0])
        npt.assert_equal(trot.stance_fractions, [0.5] * 4)
        npt.assert_equal(gait_named("walking_trot").stance_fractions, [0.6] * 4)
        pace = gait_named("pace").stance_offsets
        self.assertEqual(pace[FR], pace[RR])
        self.assertEqual(pace[FL], pace[RL])
        bound = gait_named("bound").stance_offsets
        self.assertEqual(bound[FR], bound[FL])
        self.assertEqual(bound[RR], bound[RL])
        # Lateral-sequence walk: touchdowns RR, FR, RL, FL a quarter cycle apart.
        walk = gait_named("walk")
        npt.assert_equal(walk.stance_fractions, [0.75] * 4)
        offsets = np.array(walk.stance_offsets)
        order = [RR, FR, RL, FL]
        npt.assert_allclose(np.mod(offsets[order] - offsets[RR], 1.0), [0, 0.25, 0.5, 0.75])

    def test_durations(self):
        for name in GAIT_NAMES:
            gait = gait_named(name)
            npt.assert_allclose(
                gait.stance_durations() + gait.swing_durations(), gait.cycle_duration
            )


class TestGaitSchedulerParams(unittest.TestCase):
    def test_defaults(self):
        params = GaitSchedulerParams()
        params.validate()
        self.assertEqual(
            (
                params.gait,
                params.cycle_duration,
                params.start_time,
                params.period,
                params.mpc_dt,
                params.horizon_steps,
                params.early_contact_min_progress,
            ),
            ("trot", 0.3, 1.0, 0.002, 0.03, 10, 0.5),
        )

    def test_invalid(self):
        cases = [
            (dict(cycle_duration=0.0), "controller.schedule.cycle_duration"),
            (dict(cycle_duration=-0.3), "controller.schedule.cycle_duration"),
            (dict(gait="gallop"), "controller.gait"),
            (dict(period=0.0), "controller.period"),
            (dict(start_time=-1.0), "controller.schedule.start_time"),
            (dict(mpc_dt=0.0), "controller.mpc.dt"),
            (dict(horizon_steps=0), "controller.mpc.horizon_steps"),
            (
                dict(early_contact_min_progress=0.0),
                "controller.schedule.early_contact_min_progress",
            ),
            (
                dict(early_contact_min_progress=1.5),
                "controller.schedule.early_contact_min_progress",
            ),
        ]
        for change, key in cases:
            with self.subTest(change=change):
                params = GaitSchedulerParams(**change)
                with self.assertRaisesRegex(ValueError, key):
                    params.validate()
                with self.assertRaisesRegex(ValueError, key):
                    GaitScheduler(params=params)

    def test_gait_not_in_list(self):
        with self.assertRaisesRegex(ValueError, "controller.gait"):
            GaitScheduler(params=GaitSchedulerParams(gait="trot"), gaits=[gait_named("walk")])


class TestGaitScheduler(unittest.TestCase):
    def assert_continuous(self, record):
        """No swing is interrupted, restarted or skipped ahead (module docstring)."""
        contact = record.contact > 0.5
        swing = record.swing_progress
        rate = PERIOD / np.maximum(record.swing_duration, 1e-12)
        npt.assert_equal(swing[contact], 0.0)
        self.assertTrue(np.all((swing >= 0) & (swing <= 1)))
        for n in range(1, len(swing)):
            for leg in range(4):
                before, after = swing[n - 1, leg], swing[n, leg]
                where = f"tick {n}, leg {leg}: {before} -> {after}"
                if not contact[n - 1, leg] and not contact[n, leg]:
                    self.assertGreater(after, before, where)
                    self.assertLessEqual(after - before, rate[n, leg] + EPS, where)
                elif not contact[n - 1, leg]:  # touchdown: the swing was completed
                    self.assertGreaterEqual(before, 1 - rate[n - 1, leg] - EPS, where)
                elif not contact[n, leg]:  # lift-off: the swing starts at ~0
                    self.assertLessEqual(after, rate[n, leg] + EPS, where)

    def test_ports(self):
        dut = _scheduler()
        self.assertEqual(dut.get_name(), "gait_scheduler")
        sizes = {
            "contact": 4,
            "swing_progress": 4,
            "stance_progress": 4,
            "swing_duration": 4,
            "stance_duration": 4,
            "contact_table": 40,
        }
        self.assertEqual(
            {
                dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
                for i in range(dut.num_output_ports())
            },
            sizes,
        )
        self.assertEqual(
            {
                dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
                for i in range(dut.num_input_ports())
            },
            {"gait_command": 1, "detected_contact": 4, "swing_reference": 12, "touchdown_gate": 4},
        )
        self.assertEqual(dut.gait_command_input.get_name(), "gait_command")
        self.assertEqual(dut.detected_contact_input.get_name(), "detected_contact")

    def test_default_context_stands(self):
        dut = GaitScheduler(params=GaitSchedulerParams())
        context = dut.CreateDefaultContext()
        npt.assert_equal(dut.contact_output.Eval(context), np.ones(4))
        npt.assert_equal(dut.swing_progress_output.Eval(context), np.zeros(4))
        npt.assert_equal(dut.contact_table_output.Eval(context), np.ones(40))

    def test_stand_before_start(self):
        start_time = 0.5
        dut = _scheduler("trot", start_time=start_time)
        record = _simulate(dut, start_time + 0.3)
        # Read after AdvanceTo(t): the outputs of the tick before t.
        before = record.times <= start_time + EPS
        npt.assert_equal(record.contact[before], 1.0)
        npt.assert_equal(record.swing_progress[before], 0.0)
        npt.assert_equal(record.stance_progress[before], 0.5)
        npt.assert_equal(record.swing_duration[before], 0.0)
        npt.assert_allclose(record.stance_duration[before], 0.3)
        npt.assert_equal(record.active[before], -1)
        # Far from the start the whole horizon (0.27 s) stands too.
        far = record.times < start_time - 0.3
        npt.assert_equal(record.contact_table[far], 1.0)
        # And the gait does start: the tick of start_time is the first with a swing.
        first_swing = np.argmax(np.any(record.contact < 0.5, axis=1))
        self.assertAlmostEqual(record.times[first_swing] - PERIOD, start_time)
        npt.assert_equal(record.active[first_swing:], 0)

    def test_stance_fractions_and_offsets(self):
        for name in GAIT_NAMES:
            with self.subTest(gait=name):
                gait = gait_named(name)
                cycle = gait.cycle_duration
                dut = _scheduler(name)
                record = _simulate(dut, 0.1 + 3.5 * cycle)
                ticks = int(round(cycle / PERIOD))
                window = slice(len(record.times) - ticks, len(record.times))
                contact = record.contact[window] > 0.5
                npt.assert_allclose(
                    contact.mean(axis=0), gait.stance_fractions, atol=PERIOD / cycle + EPS
                )
                npt.assert_allclose(
                    record.swing_duration[window] + record.stance_duration[window],
                    cycle,
                    atol=1e-12,
                )
                npt.assert_allclose(
                    record.stance_duration[window],
                    np.tile(gait.stance_durations(), (ticks, 1)),
                    atol=1e-12,
                )
                # Stance starts (swing -> stance) happen at the gait phase of the offsets.
                previous = record.contact[window.start - 1 : window.stop - 1] > 0.5
                phases = record.phase[window]
                for leg in range(4):
                    starts = np.flatnonzero(contact[:, leg] & ~previous[:, leg])
                    if gait.stance_fractions[leg] == 1.0:
                        self.assertEqual(len(starts), 0)
                        npt.assert_equal(contact[:, leg], True)
                        continue
                    self.assertEqual(len(starts), 1, f"leg {leg}")
                    self.assertLessEqual(
                        _circular_distance(phases[starts[0]], gait.stance_offsets[leg]),
                        PERIOD / cycle + EPS,
                        f"leg {leg}",
                    )
                self.assert_continuous(record)

    def test_trot_pairs(self):
        dut = _scheduler("trot")
        record = _simulate(dut, 1.0)
        started = record.active >= 0
        contact = record.contact[started]
        self.assertGreater(len(contact), 300)
        npt.assert_equal(contact[:, FR], contact[:, RL])
        npt.assert_equal(contact[:, FL], contact[:, RR])
        npt.assert_equal(contact[:, FR], 1 - contact[:, FL])
        npt.assert_equal(
            record.swing_progress[started][:, FR], record.swing_progress[started][:, RL]
        )
        # Half a cycle (75 ticks) apart exactly.
        half = 75
        npt.assert_equal(contact[half:, FR], contact[:-half, FL])
        npt.assert_allclose(
            record.swing_progress[started][half:, FR],
            record.swing_progress[started][:-half, FL],
            atol=1e-9,
        )

    def test_switch_from_stand(self):
        for name in GAIT_NAMES:
            with self.subTest(gait=name):
                dut = _scheduler(name, start_time=0.2)
                record = _simulate(dut, 0.2 + 2.2 * gait_named(name).cycle_duration)
                self.assert_continuous(record)
                first = np.argmax(record.active >= 0)
                # At the switch every leg is in stance or exactly at lift-off.
                npt.assert_equal(record.swing_progress[first], 0.0)
                npt.assert_equal(record.contact[first - 1], 1.0)

    def test_switch_between_gaits(self):
        gaits = [gait_named(name) for name in GAIT_NAMES]
        for a, b in itertools.permutations(range(len(gaits)), 2):
            for command_time in (0.35, 0.42):
                with self.subTest(
                    from_gait=gaits[a].name, to_gait=gaits[b].name, command_time=command_time
                ):
                    dut = _scheduler(gaits[a].name, start_time=0.1, gaits=gaits)
                    tick = int(round(command_time / PERIOD))
                    # Room for the wait (<= one old cycle), a hold (<= one new cycle) and
                    # one steady cycle of the new gait.
                    duration = (
                        command_time + gaits[a].cycle_duration + 2 * gaits[b].cycle_duration + 0.02
                    )
                    commands = {0: a, tick: b}
                    record = _simulate(dut, duration, commands=commands)
                    self.assert_continuous(record)
                    self.assert_table_consistent(record, commands)
                    # The switch waits at most one cycle of the old gait.
                    switched = np.flatnonzero(record.active == b)
                    self.assertGreater(len(switched), 0)
                    self.assertLessEqual(
                        record.times[switched[0]] - command_time,
                        gaits[a].cycle_duration + 2 * PERIOD,
                    )
                    npt.assert_equal(record.active[switched[0] :], b)
                    # A leg that touches down is held rather than lifted off at once.
                    s = switched[0]
                    just_landed = record.contact[s - 1] < 0.5
                    npt.assert_equal(record.contact[s][just_landed], 1.0)
                    # Holds end: over the last cycle every leg runs the new gait.
                    ticks = int(round(gaits[b].cycle_duration / PERIOD))
                    npt.assert_allclose(
                        (record.contact[-ticks:] > 0.5).mean(axis=0),
                        gaits[b].stance_fractions,
                        atol=PERIOD / gaits[b].cycle_duration + EPS,
                    )

    def test_same_pattern_switch_keeps_phase(self):
        for name, command_tick in (("trot", 200), ("trot", 230), ("walking_trot", 213)):
            with self.subTest(gait=name, command_tick=command_tick):
                gait = gait_named(name)
                slow = dataclasses.replace(gait, name="slow", cycle_duration=0.4)
                dut = _scheduler(name, gaits=[gait, slow])
                record = _simulate(dut, 1.2, commands={0: 0, command_tick: 1})
                switch = np.argmax(record.active == 1)
                self.assertGreater(switch, command_tick)
                self.assertLess(
                    _circular_distance(record.phase[switch], record.phase[switch - 1]),
                    PERIOD / 0.3 + EPS,
                )
                self.assert_continuous(record)
                npt.assert_allclose(
                    record.swing_duration[switch:],
                    np.broadcast_to(slow.swing_durations(), record.swing_duration[switch:].shape),
                )
        # Tick 213 was in the walking trot's double support: the switch was immediate.
        self.assertEqual(switch, command_tick + 1)

    def assert_table_consistent(self, record, commands):
        """Row 0 of every contact_table is `contact`; row k is the `contact` read k mpc_dt
        (15 ticks) later. Returns how many compared tables spanned the start and a switch."""
        steps, stride = 10, 15
        table = record.contact_table.reshape(-1, steps, 4)
        npt.assert_equal(table[:, 0, :], record.contact)
        spans_start = spans_switch = 0
        for n in range(len(table) - stride * (steps - 1)):
            horizon = n + stride * (steps - 1)
            # A table assumes the command stays; skip those made before a later command.
            if any(n <= tick < horizon for tick in commands if tick > 0):
                continue
            npt.assert_equal(
                table[n], record.contact[n : horizon + 1 : stride], err_msg=f"table of tick {n}"
            )
            if record.active[n] == -1 and record.active[horizon] >= 0:
                spans_start += 1
            if 0 <= record.active[n] != record.active[horizon]:
                spans_switch += 1
        return spans_start, spans_switch

    def test_contact_table(self):
        gaits = [gait_named("trot"), gait_named("walk"), gait_named("bound")]
        dut = _scheduler("trot", start_time=0.2, gaits=gaits)
        # Commands right after ticks 300 (trot -> walk) and 650 (walk -> bound).
        commands = {0: 0, 300: 1, 650: 2}
        record = _simulate(dut, 1.8, commands=commands)
        spans_start, spans_switch = self.assert_table_consistent(record, commands)
        # The comparison covered the stand -> trot switch and the commanded switches.
        self.assertGreater(spans_start, 100)
        self.assertGreater(spans_switch, 20)

    def test_cycles_off_the_tick_grid(self):
        # Cycle durations, a start time and segment boundaries that fall between ticks.
        gaits = [gait_named("trot", 0.317), gait_named("walk", 0.533), gait_named("bound", 0.291)]
        dut = _scheduler("trot", cycle_duration=0.317, start_time=0.1031, gaits=gaits)
        commands = {0: 0, 301: 1, 777: 2}
        record = _simulate(dut, 2.2, commands=commands)
        self.assert_continuous(record)
        spans_start, spans_switch = self.assert_table_consistent(record, commands)
        self.assertGreater(spans_start, 0)
        self.assertGreater(spans_switch, 0)
        npt.assert_equal(np.unique(record.active), [-1, 0, 1, 2])
        ticks = int(0.291 / PERIOD)
        npt.assert_allclose(
            (record.contact[-ticks:] > 0.5).mean(axis=0), 0.5, atol=2 * PERIOD / 0.291
        )

    def test_outputs_are_state_derived(self):
        calls = []

        class CountingScheduler(GaitScheduler):
            def _calc_contact_table(self, context, output):
                calls.append(context.get_time())
                super()._calc_contact_table(context, output)

        dut = CountingScheduler(params=GaitSchedulerParams(start_time=0.0))
        context = dut.CreateDefaultContext()
        dut.contact_table_output.Eval(context)
        context.SetTime(0.001)
        dut.gait_command_input.FixValue(context, [0])
        dut.contact_table_output.Eval(context)
        self.assertEqual(len(calls), 1)
        simulator = Simulator(dut, context)
        simulator.AdvanceTo(0.01)
        dut.contact_table_output.Eval(context)
        self.assertEqual(len(calls), 2)

    def test_bad_command(self):
        dut = _scheduler("trot")
        simulator = Simulator(dut)
        dut.gait_command_input.FixValue(simulator.get_mutable_context(), [3])
        with self.assertRaisesRegex(Exception, "gait_command"):
            simulator.AdvanceTo(0.01)


if __name__ == "__main__":
    unittest.main()
