"""The weighing: the robot's mass from its foot sensors and accelerometer while it stands."""

import unittest

import numpy as np
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator

from quad_drake.control.controller_config import ControllerConfig
from quad_drake.estimation.mass_estimator import MassEstimator, MassEstimatorParams, mass_scale
from quad_drake.robot.model import Robot, RobotConfig

GRAVITY = 9.81


class TestMassEstimator(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.robot = Robot(RobotConfig("a1"))

    def make_dut(
        self, *, forces, acceleration=(0.0, 0.0, GRAVITY), contact=(1, 1, 1, 1), start_time=1.0
    ):
        dut = MassEstimator(
            robot=self.robot, params=MassEstimatorParams(enabled=True), start_time=start_time
        )
        context = dut.CreateDefaultContext()
        dut.foot_forces_input.FixValue(context, np.asarray(forces, dtype=float))
        dut.imu_acceleration_input.FixValue(context, np.asarray(acceleration, dtype=float))
        dut.contact_input.FixValue(context, np.asarray(contact, dtype=float))
        return dut, context

    def scale_at(self, dut, context, time):
        simulator = Simulator(dut, context)
        simulator.AdvanceTo(time)
        return float(dut.mass_scale_output.Eval(context)[0])

    def test_weighs_a_lighter_robot_once_the_window_ends(self):
        # 0.9 of the model's weight on four feet, the body at rest (|a_spec| = g).
        weight = 0.9 * self.robot.mass * GRAVITY
        dut, context = self.make_dut(forces=np.full(4, weight / 4))
        self.assertEqual(dut.get_name(), "mass_estimator")
        self.assertEqual(self.scale_at(dut, context, 0.99), 1.0)  # the model's until then
        self.assertAlmostEqual(self.scale_at(dut, context, 1.2), 0.9, places=9)

    def test_an_accelerating_body_is_not_a_heavier_one(self):
        """Pushing up at 1 m/s^2 takes m (g + 1) of force: the specific force says so."""
        force = self.robot.mass * (GRAVITY + 1.0)
        dut, context = self.make_dut(
            forces=np.full(4, force / 4), acceleration=(0.0, 0.0, GRAVITY + 1.0)
        )
        self.assertAlmostEqual(self.scale_at(dut, context, 1.1), 1.0, places=9)

    def test_samples_need_all_four_feet(self):
        dut, context = self.make_dut(forces=np.full(4, 30.0), contact=(1, 1, 1, 0))
        self.assertEqual(self.scale_at(dut, context, 1.2), 1.0)

    def test_off_disabled_and_clamped(self):
        dut = MassEstimator(robot=self.robot, params=MassEstimatorParams(), start_time=1.0)
        context = dut.CreateDefaultContext()
        Simulator(dut, context).AdvanceTo(1.2)  # no event declared: inputs unconnected
        self.assertEqual(float(dut.mass_scale_output.Eval(context)[0]), 1.0)
        # Twice the weight is a sensor fault, not a payload: clamped to 1 + 0.3.
        self.assertAlmostEqual(
            mass_scale(
                2 * self.robot.mass * GRAVITY,
                GRAVITY,
                model_mass=self.robot.mass,
                max_deviation=0.3,
            ),
            1.3,
        )
        self.assertEqual(mass_scale(10.0, 0.0, model_mass=1.0, max_deviation=0.3), 1.0)

    def test_ratio_of_the_averages(self):
        forces = np.array([100.0, 120.0])
        accelerations = np.array([9.0, 11.0])
        assert_allclose(
            mass_scale(forces.sum(), accelerations.sum(), model_mass=11.0, max_deviation=0.5),
            220.0 / 20.0 / 11.0,
        )

    def test_window_is_the_last_half_of_the_stand(self):
        """With the gait starting at 2 s the robot is weighed over [1, 2) s: by 1.99 s it
        still reports the model's mass, after 2 s the weighed one."""
        weight = 0.95 * self.robot.mass * GRAVITY
        dut, context = self.make_dut(forces=np.full(4, weight / 4), start_time=2.0)
        self.assertEqual(self.scale_at(dut, context, 1.99), 1.0)
        self.assertAlmostEqual(self.scale_at(dut, context, 2.2), 0.95, places=9)
        ControllerConfig(mass=MassEstimatorParams(enabled=True)).validate()


if __name__ == "__main__":
    unittest.main()
