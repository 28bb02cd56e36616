"""The safe stand (control/safe_stand.py): the outage is the time since a solver's last
success; the locomotion command passes until an outage exceeds the bound, then the stand's
command takes over for good, the feet going to the nominal stance and carrying m g."""

import unittest

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.systems.analysis import Simulator

from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.control import motor_command
from quad_drake.control.controller_config import ControllerConfig
from quad_drake.control.safe_stand import (
    SafeStandParams,
    SafeStandSupervisor,
    SolverWatch,
    handover_record,
    watch_solver,
)
from quad_drake.control.stand_controller import StandControllerParams, weight_distribution
from quad_drake.robot.leg_kinematics import leg_jacobians_in_base
from quad_drake.robot.model import Robot, RobotConfig

GRAVITY = 9.81


class TestWatchSolver(unittest.TestCase):
    def test_outage_is_the_time_since_the_last_success(self):
        watch = SolverWatch(attempts=3, failures=0, last_success=0.1)
        watch, outage = watch_solver(watch, attempts=4, failures=0, time=0.2)
        self.assertEqual((watch.last_success, outage), (0.2, 0.0))
        watch, outage = watch_solver(watch, attempts=6, failures=2, time=0.3)  # both failed
        self.assertAlmostEqual(outage, 0.1)
        watch, outage = watch_solver(watch, attempts=6, failures=2, time=0.35)  # none due
        self.assertAlmostEqual(outage, 0.15)
        watch, outage = watch_solver(watch, attempts=8, failures=3, time=0.4)  # one worked
        self.assertEqual((watch.last_success, outage), (0.4, 0.0))


class TestSafeStandSupervisor(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.robot = Robot(RobotConfig())

    def make_dut(self, *, wbic=False):
        dut = SafeStandSupervisor(
            robot=self.robot,
            params=SafeStandParams(max_solver_outage=0.1, transition=0.2),
            stand=StandControllerParams(),
            period=CONTROL_PERIOD,
        )
        context = dut.CreateDefaultContext()
        self.locomotion = np.arange(motor_command.MOTOR_COMMAND_SIZE, dtype=float)
        dut.locomotion_command_input.FixValue(context, self.locomotion)
        q = self.robot.nominal_joint_positions + 0.1  # not the stance it will go to
        dut.joint_positions_input.FixValue(context, q)
        dut.mpc_statistics_input.FixValue(context, [1.0, 0.0])
        if wbic:
            dut.wbic_statistics_input.FixValue(context, [1.0, 0.0, 0.0])
        simulator = Simulator(dut, context)
        simulator.Initialize()
        return dut, context, simulator

    def test_passes_the_locomotion_command_while_the_solvers_work(self):
        dut, context, simulator = self.make_dut()
        for step in range(1, 20):
            dut.mpc_statistics_input.FixValue(context, [1.0 + step, 0.0])
            simulator.AdvanceTo(0.03 * step)
        assert_array_equal(dut.motor_command_output.Eval(context), self.locomotion)
        status = dut.status_output.Eval(context)
        self.assertEqual(status[0], -1.0)
        self.assertLessEqual(status[3], 0.03 + 1e-9)
        self.assertIsNone(handover_record(status))

    def test_an_mpc_outage_past_the_bound_hands_over_for_good(self):
        dut, context, simulator = self.make_dut()
        simulator.AdvanceTo(0.01)
        dut.mpc_statistics_input.FixValue(context, [5.0, 4.0])  # every solve since failed
        simulator.AdvanceTo(0.09)
        assert_array_equal(dut.motor_command_output.Eval(context), self.locomotion)
        simulator.AdvanceTo(0.15)
        record = handover_record(dut.status_output.Eval(context))
        self.assertEqual(record["cause"], "mpc")
        self.assertGreater(record["outage_s"], 0.1)
        self.assertLess(record["time_s"], 0.11)
        self.assertFalse(np.allclose(dut.motor_command_output.Eval(context), self.locomotion))
        # The MPC recovers: the stand stays.
        dut.mpc_statistics_input.FixValue(context, [9.0, 4.0])
        simulator.AdvanceTo(0.5)
        self.assertEqual(
            handover_record(dut.status_output.Eval(context))["time_s"], record["time_s"]
        )
        q_desired, v_desired, kp, kd, tau = motor_command.unpack(
            dut.motor_command_output.Eval(context)
        )
        # After the transition: the nominal stance, at rest, with the stand's gains, and
        # the feed-forward torque is -J^T f of forces carrying m g.
        assert_allclose(q_desired, self.robot.nominal_joint_positions, atol=1e-6)
        assert_allclose(v_desired, np.zeros(12), atol=1e-12)
        assert_allclose(kp, np.full(12, StandControllerParams().kp))
        assert_allclose(kd, np.full(12, StandControllerParams().kd))
        forces = weight_distribution(self.robot, self.robot.nominal_p_BF)
        assert_allclose(forces.sum(), self.robot.mass * GRAVITY, rtol=1e-9)
        jacobians = leg_jacobians_in_base(self.robot, q_desired)
        assert_allclose(tau, (-jacobians[:, 2, :] * forces[:, None]).reshape(12), atol=1e-9)

    def test_a_wbic_outage_is_watched_too(self):
        dut, context, simulator = self.make_dut(wbic=True)
        for step in range(1, 40):
            dut.mpc_statistics_input.FixValue(context, [1.0 + step, 0.0])
            dut.wbic_statistics_input.FixValue(context, [1.0 + step, float(step), 0.0])
            simulator.AdvanceTo(0.005 * step)
        record = handover_record(dut.status_output.Eval(context))
        self.assertEqual(record["cause"], "wbic")

    def test_the_bound_is_at_most_the_mpc_horizon(self):
        config = ControllerConfig()
        config.safe_stand.max_solver_outage = 1.0
        with self.assertRaises(ValueError) as raised:
            config.validate()
        self.assertIn("controller.safe_stand.max_solver_outage", str(raised.exception))
