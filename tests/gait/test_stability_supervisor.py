"""The stability supervisor (gait/stability_supervisor.py): the gait pauses while the trunk
tips, and resumes when it is calm again or after the longest pause."""

import math
import tempfile
import unittest
from pathlib import Path

import numpy as np
import numpy.testing as npt
from pydrake.systems.analysis import Simulator

from quad_drake.control.controller_diagram import ControllerConfig, make_controller_diagram
from quad_drake.gait.stability_supervisor import (
    StabilitySupervisor,
    StabilitySupervisorParams,
)
from quad_drake.robot.model import Robot, RobotConfig
from quad_drake.scenario import load_scenario
from quad_drake.simulation.runner import RunOptions, run_scenario

PERIOD = 0.002
START = 1.0
GAIT, STAND = 0, 1
PARAMS = StabilitySupervisorParams(max_roll_error=0.2, max_pitch_error=0.25,
                                   resume_error=0.08, resume_hold=0.2, min_pause=0.3,
                                   max_pause=1.0)
COMMAND = [0.3, 0.05, 0.1]


def _base_state(roll=0.0, pitch=0.0):
    """Estimator base_state with the given roll and pitch (yaw 0)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    state = np.zeros(13)
    state[0:4] = [cr * cp, sr * cp, cr * sp, -sr * sp]  # Rz(0) Ry(pitch) Rx(roll)
    state[4:7] = [0.0, 0.0, 0.3]
    return state


def _desired_state(roll=0.0, pitch=0.0):
    state = np.zeros(12)
    state[0:2] = [roll, pitch]
    return state


class TestStabilitySupervisor(unittest.TestCase):
    def setUp(self):
        self.dut = StabilitySupervisor(params=PARAMS, period=PERIOD, start_time=START,
                                       gait_index=GAIT, stand_index=STAND)
        self.context = self.dut.CreateDefaultContext()
        self.dut.command_input.FixValue(self.context, COMMAND)
        self.simulator = Simulator(self.dut, self.context)
        self._attitude(roll=0.0)

    def _attitude(self, *, roll=0.0, pitch=0.0, desired_roll=0.0, desired_pitch=0.0):
        self.dut.base_state_input.FixValue(self.context, _base_state(roll, pitch))
        self.dut.desired_state_input.FixValue(
            self.context, _desired_state(desired_roll, desired_pitch))

    def _advance(self, time):
        self.simulator.AdvanceTo(time)

    def _paused(self):
        gait_command = self.dut.gait_command_output.Eval(self.context)[0]
        return gait_command == STAND

    def test_ports(self):
        self.assertEqual(self.dut.get_name(), "stability_supervisor")
        self.assertEqual(self.dut.gait_command_output.size(), 1)
        self.assertEqual(self.dut.command_output.size(), 3)
        self.assertEqual(self.dut.statistics_output.size(), 3)

    def test_the_attitude_error_is_against_the_reference(self):
        self._attitude(roll=0.1, pitch=-0.45, desired_roll=0.05, desired_pitch=-0.5)
        npt.assert_allclose(self.dut.attitude_errors(self.context), [0.05, 0.05], atol=1e-12)

    def test_no_pause_before_the_gait_starts(self):
        self._attitude(roll=0.5)
        self._advance(START - 0.1)
        self.assertFalse(self._paused())
        npt.assert_array_equal(self.dut.command_output.Eval(self.context), COMMAND)

    def test_a_pitch_the_reference_asks_for_is_no_error(self):
        # On a flight the walking plane asks for the flight's pitch.
        self._attitude(pitch=-0.45, desired_pitch=-0.45)
        self._advance(START + 0.5)
        self.assertFalse(self._paused())

    def test_tipping_pauses_and_calm_resumes(self):
        self._advance(START + 0.1)
        self.assertFalse(self._paused())
        self._attitude(roll=0.21)
        self._advance(START + 0.1 + 2 * PERIOD)
        self.assertTrue(self._paused())
        npt.assert_array_equal(self.dut.command_output.Eval(self.context), [0.0, 0.0, 0.0])
        pause_start = START + 0.1 + PERIOD
        # Calm from 0.1 s into the pause: it resumes after min_pause (0.3 s), not before.
        self._advance(pause_start + 0.1)
        self._attitude(roll=0.05)
        self._advance(pause_start + PARAMS.min_pause - 2 * PERIOD)
        self.assertTrue(self._paused())
        self._advance(pause_start + PARAMS.min_pause + 2 * PERIOD)
        self.assertFalse(self._paused())
        npt.assert_array_equal(self.dut.command_output.Eval(self.context), COMMAND)
        paused, pauses, paused_time = self.dut.statistics_output.Eval(self.context)
        self.assertEqual((paused, pauses), (0.0, 1.0))
        npt.assert_allclose(paused_time, PARAMS.min_pause, atol=2 * PERIOD)

    def test_calm_must_hold(self):
        self._advance(START + 0.1)
        self._attitude(pitch=0.3)  # over max_pitch_error
        self._advance(START + 0.1 + 2 * PERIOD)
        self.assertTrue(self._paused())
        # Calm for 0.15 s only (resume_hold 0.2 s), then tipping again: still paused.
        self._advance(START + 0.3)
        self._attitude(pitch=0.0)
        self._advance(START + 0.45)
        self._attitude(pitch=0.1)
        self._advance(START + 0.5)
        self.assertTrue(self._paused())
        self._attitude(pitch=0.0)
        self._advance(START + 0.5 + PARAMS.resume_hold - 2 * PERIOD)
        self.assertTrue(self._paused())
        self._advance(START + 0.5 + PARAMS.resume_hold + 2 * PERIOD)
        self.assertFalse(self._paused())

    def test_a_pause_ends_at_max_pause(self):
        self._advance(START + 0.1)
        self._attitude(roll=-0.3)
        self._advance(START + 0.1 + 2 * PERIOD)
        self.assertTrue(self._paused())
        pause_start = START + 0.1 + PERIOD
        self._advance(pause_start + PARAMS.max_pause - 2 * PERIOD)
        self.assertTrue(self._paused())
        self._advance(pause_start + PARAMS.max_pause + 2 * PERIOD)
        # Never calm, yet walking again; and the next tick pauses again (a new pause).
        statistics = self.dut.statistics_output.Eval(self.context)
        self.assertEqual(statistics[1], 2.0)
        npt.assert_allclose(statistics[2], PARAMS.max_pause, atol=3 * PERIOD)

    def test_params(self):
        self.assertFalse(StabilitySupervisorParams().enabled)
        self.assertTrue(StabilitySupervisorParams(max_pitch_error=0.2).enabled)
        StabilitySupervisorParams().validate()
        PARAMS.validate()
        for bad, message in [
                (dict(max_roll_error=-0.1), "controller.supervisor.max_roll_error"),
                (dict(max_roll_error=0.05), "controller.supervisor.resume_error: must be below"),
                (dict(max_roll_error=0.2, min_pause=0.5, max_pause=0.4),
                 "controller.supervisor.max_pause"),
                (dict(max_roll_error=0.2, resume_hold=math.nan),
                 "controller.supervisor.resume_hold")]:
            with self.subTest(bad=bad):
                with self.assertRaisesRegex(ValueError, message):
                    StabilitySupervisorParams(**bad).validate()


class TestStabilitySupervisorInTheController(unittest.TestCase):
    def test_baseline_has_no_supervisor(self):
        config = ControllerConfig(supervisor=StabilitySupervisorParams(max_roll_error=0.2),
                                  baseline=True)
        self.assertFalse(config.resolved().supervisor.enabled)
        robot = Robot(RobotConfig(name="a1"))
        names = lambda diagram: {system.get_name() for system in diagram.GetSystems()}
        self.assertNotIn("stability_supervisor",
                         names(make_controller_diagram(robot=robot, config=config)))
        config.baseline = False
        self.assertIn("stability_supervisor",
                      names(make_controller_diagram(robot=robot, config=config)))

    def test_a_pause_stands_the_trot_on_four_feet(self):
        # A threshold the flat trot's own attitude error crosses: the trot pauses at once.
        scenario = load_scenario(scenario_name="trot_flat", scenario_text=(
            "controller: {supervisor: {max_roll_error: 0.002, max_pitch_error: 0.002, "
            "resume_error: 0.001, min_pause: 0.3, max_pause: 0.6}}"))
        with tempfile.TemporaryDirectory() as directory:
            logs_path = Path(directory) / "logs.npz"
            report = run_scenario(scenario, "trot_flat",
                                  RunOptions(duration=2.5, logs_path=logs_path))
            logs = np.load(logs_path)
            times = logs["planned_contact_t"] if "planned_contact_t" in logs else None
            contact = logs["planned_contact"] if "planned_contact" in logs else None
        self.assertFalse(report["fell"])
        self.assertGreaterEqual(report["supervisor"]["pauses"], 1)
        self.assertGreater(report["supervisor"]["paused_time_s"], 0.3)
        self.assertIsNotNone(contact, "the logs have the planned contact")
        # The trot never has four feet in stance; the pause, after its switch (the swinging
        # legs' touchdown, at most a swing of 0.15 s), has them for the rest of the pause.
        four = np.all(contact > 0.5, axis=1) & (times > START + 0.05)
        longest, run = 0, 0
        for value in four:
            run = run + 1 if value else 0
            longest = max(longest, run)
        log_period = times[1] - times[0]
        self.assertGreaterEqual(longest * log_period, 0.3 - 0.15)


if __name__ == "__main__":
    unittest.main()
