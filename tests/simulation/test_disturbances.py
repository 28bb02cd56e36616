"""The scenario's disturbances (simulation/disturbances.py): a push is a world-frame force
on its body for its window and nothing outside it; a payload adds its mass to the robot;
bad entries are refused naming their key; a push moves the robot."""

import unittest

import numpy as np
import pytest
from numpy.testing import assert_allclose

from quad_drake.common.config_loading import ConfigError
from quad_drake.scenario import load_scenario
from quad_drake.simulation.disturbances import Payload, Push, push_force


def _initialized(scenario_name: str, disturbances: str):
    """(sim, simulator) of the scenario with these disturbances, initialized."""
    from quad_drake.simulation.diagram_builder import make_diagram
    from quad_drake.simulation.runner import prepare_simulator

    scenario = load_scenario(
        scenario_name=scenario_name, scenario_text=f"disturbances: {disturbances}"
    )
    sim = make_diagram(scenario)
    simulator = prepare_simulator(scenario, sim)
    simulator.Initialize()
    return sim, simulator


class TestPushWindow(unittest.TestCase):
    def test_force_only_inside_its_window(self):
        pushes = [Push(start_time=1.0, duration=0.1, force=[0.0, 80.0, 0.0])]
        self.assertEqual(push_force(pushes, 0.99), [])
        ((index, force),) = push_force(pushes, 1.05)
        self.assertEqual(index, 0)
        assert_allclose(force, [0.0, 80.0, 0.0])
        self.assertEqual(push_force(pushes, 1.1), [])
        self.assertAlmostEqual(pushes[0].impulse, 8.0)

    def test_push_source_output_on_the_trunk(self):
        from quad_drake.simulation.diagram_builder import make_diagram

        scenario = load_scenario(
            scenario_name="stand",
            scenario_text="disturbances: [!Push {start_time: 0.5, duration: 0.2, force: [10, 0, 0]}]",
        )
        sim = make_diagram(scenario)
        source = sim.diagram.GetSubsystemByName("push_source")
        context = source.CreateDefaultContext()
        context.SetTime(0.6)
        (applied,) = source.applied_spatial_force_output.Eval(context)
        trunk = sim.plant.GetBodyByName(sim.robot.trunk_body_name)
        self.assertEqual(applied.body_index, trunk.index())
        assert_allclose(applied.F_Bq_W.translational(), [10.0, 0.0, 0.0])
        assert_allclose(applied.F_Bq_W.rotational(), np.zeros(3))
        context.SetTime(0.8)
        self.assertEqual(source.applied_spatial_force_output.Eval(context), [])


class TestPayload(unittest.TestCase):
    def test_payload_adds_its_mass(self):
        from quad_drake.simulation.diagram_builder import make_diagram

        def robot_mass(text):
            scenario = load_scenario(scenario_name="stand", scenario_text=text)
            sim = make_diagram(scenario)
            context = sim.plant.CreateDefaultContext()
            return sim.plant.CalcTotalMass(context, [sim.model_instance])

        bare = robot_mass("{}")
        loaded = robot_mass("disturbances: [!Payload {mass: 3.0, offset: [0.05, 0, 0.04]}]")
        self.assertAlmostEqual(loaded - bare, 3.0, places=9)


class TestValidation(unittest.TestCase):
    def test_bad_entries_name_their_key(self):
        for text, key in (
            ("[!Push {force: [0, 80]}]", "disturbances[0].force"),
            ("[!Push {duration: 0.0}]", "disturbances[0].duration"),
            ("[!Push {body: wing}]", "disturbances[0].body"),
            ("[!Payload {}, !Payload {mass: -1.0}]", "disturbances[1].mass"),
            ("[!Push {force: [0, .nan, 0]}]", "disturbances[0].force"),
        ):
            with self.subTest(text=text):
                with self.assertRaises(ConfigError) as raised:
                    load_scenario(scenario_name="stand", scenario_text=f"disturbances: {text}")
                self.assertIn(key, str(raised.exception))

    def test_payload_and_push_together(self):
        scenario = load_scenario(
            scenario_name="stand", scenario_text="disturbances: [!Push {}, !Payload {mass: 1.0}]"
        )
        self.assertIsInstance(scenario.disturbances[0], Push)
        self.assertIsInstance(scenario.disturbances[1], Payload)


class TestPushMovesTheRobot(unittest.TestCase):
    @pytest.mark.slow
    def test_a_lateral_push_moves_the_standing_robot_sideways(self):
        from quad_drake.simulation.runner import RunOptions, run_scenario

        def final_y(text):
            scenario = load_scenario(scenario_name="trot_flat", scenario_text=text)
            report = run_scenario(scenario, "trot_flat", RunOptions(duration=3.0))
            self.assertFalse(report["fell"])
            return report["final_base_position_W"][1], report

        y_still, _ = final_y("{}")
        y_pushed, report = final_y(
            "disturbances: [!Push {start_time: 2.0, duration: 0.1, force: [0, 150, 0]}]"
        )
        self.assertGreater(y_pushed - y_still, 0.05)
        self.assertEqual(report["disturbances"][0]["kind"], "Push")
        self.assertAlmostEqual(report["disturbances"][0]["impulse_Ns"], 15.0)


class TestSensorDropoutAndWeakMotor(unittest.TestCase):
    def test_dropout_windows_and_torque_fractions(self):
        from quad_drake.simulation.disturbances import (
            MotorWeakness,
            SensorDropout,
            foot_dropouts,
            torque_fractions,
        )

        ((legs, start, end),) = foot_dropouts(
            [SensorDropout(legs=["FR", "RL"], start_time=1.0, duration=0.2), Payload()]
        )
        assert_allclose(legs, [True, False, False, True])
        self.assertEqual((start, end), (1.0, 1.2))
        fractions = torque_fractions(
            [
                MotorWeakness(joints=["FR_calf"], torque_fraction=0.5),
                MotorWeakness(joints=["FR_calf", "RL_hip"], torque_fraction=0.8),
            ]
        )
        expected = np.ones(12)
        expected[2], expected[9] = 0.5, 0.8
        assert_allclose(fractions, expected)

    def test_a_lost_foot_sensor_reads_no_force(self):
        sim, simulator = _initialized(
            "stand", "[!SensorDropout {legs: [FL], start_time: 0.6, duration: 0.1}]"
        )
        sensors = sim.diagram.GetSubsystemByName("foot_force_sensors")
        context = sensors.GetMyContextFromRoot(simulator.get_context())
        simulator.AdvanceTo(0.65)
        during = sensors.foot_forces_output.Eval(context).copy()
        simulator.AdvanceTo(0.75)
        after = sensors.foot_forces_output.Eval(context).copy()
        self.assertEqual(during[1], 0.0)
        self.assertTrue(np.all(during[[0, 2, 3]] > 10.0), during)
        self.assertGreater(after[1], 10.0)

    def test_a_weak_motor_saturates_at_its_fraction(self):
        from quad_drake.control import motor_command
        from quad_drake.control.motor_drivers import MotorDriverConfig, MotorDrivers
        from tests.a1_plant import a1_plant

        a1 = a1_plant()
        maps = a1.maps
        weakness = np.ones(12)
        weakness[2] = 0.5
        dut = MotorDrivers(
            robot=a1.robot, index_maps=maps, config=MotorDriverConfig(), weakness=weakness
        )
        context = dut.CreateDefaultContext()
        zeros = np.zeros(12)
        command = motor_command.pack(zeros, zeros, zeros, zeros, np.full(12, 1e4))
        dut.motor_command_input.FixValue(context, command)
        dut.plant_state_input.FixValue(context, np.zeros(maps.nq + maps.nv))
        torques = dut.joint_torques(context)
        expected = a1.robot.torque_limits.copy()
        expected[2] *= 0.5
        assert_allclose(torques, expected)

    def test_a_non_finite_command_gives_no_nan_torque(self):
        from quad_drake.control import motor_command
        from quad_drake.control.motor_drivers import MotorDriverConfig, MotorDrivers
        from tests.a1_plant import a1_plant

        a1 = a1_plant()
        dut = MotorDrivers(robot=a1.robot, index_maps=a1.maps, config=MotorDriverConfig())
        context = dut.CreateDefaultContext()
        tau = np.full(12, 1.0)
        tau[4] = np.nan
        zeros = np.zeros(12)
        dut.motor_command_input.FixValue(
            context, motor_command.pack(zeros, zeros, zeros, zeros, tau)
        )
        dut.plant_state_input.FixValue(context, np.zeros(a1.maps.nq + a1.maps.nv))
        torques = dut.joint_torques(context)
        self.assertTrue(np.all(np.isfinite(torques)))
        self.assertEqual(torques[4], 0.0)
        self.assertEqual(torques[3], 1.0)

    def test_a_lost_imu_holds_its_last_readings(self):
        sim, simulator = _initialized(
            "trot_flat", "[!SensorDropout {sensor: imu, start_time: 2.0, duration: 0.1}]"
        )
        imu = sim.diagram.GetSubsystemByName("imu")
        context = imu.GetMyContextFromRoot(simulator.get_context())
        ports = (imu.orientation_output, imu.angular_velocity_output, imu.acceleration_output)
        simulator.AdvanceTo(2.02)
        first = [port.Eval(context).copy() for port in ports]
        simulator.AdvanceTo(2.08)
        later = [port.Eval(context).copy() for port in ports]
        for a, b in zip(first, later):
            assert_allclose(a, b)  # held
        simulator.AdvanceTo(2.15)
        after = [port.Eval(context).copy() for port in ports]
        self.assertFalse(np.allclose(after[1], later[1]))  # live again (the trot moves)


class TestSensorBiasAndSolverFailure(unittest.TestCase):
    def test_bad_entries_name_their_key(self):
        for text, key in (
            ("[!SensorBias {sensor: lidar}]", "disturbances[0].sensor"),
            ("[!SensorBias {bias: [0, .inf, 0]}]", "disturbances[0].bias"),
            ("[!SolverFailure {component: planner}]", "disturbances[0].component"),
            ("[!SolverFailure {duration: -0.1}]", "disturbances[0].duration"),
        ):
            with self.subTest(text=text):
                with self.assertRaises(ConfigError) as raised:
                    load_scenario(scenario_name="stand", scenario_text=f"disturbances: {text}")
                self.assertIn(key, str(raised.exception))

    def test_a_gyroscope_bias_offsets_the_rates_and_drifts_the_yaw(self):
        from pydrake.common.eigen_geometry import Quaternion
        from pydrake.math import RollPitchYaw

        from quad_drake.simulation.diagram_builder import make_diagram

        def imu_readings(disturbances):
            # Noise off: each Diagram's RandomSource draws its own samples.
            scenario = load_scenario(
                scenario_name="stand",
                scenario_text="sensors: {imu: {accelerometer_noise: 0.0, gyroscope_noise: 0.0, "
                f"attitude_noise: 0.0}}}}\ndisturbances: {disturbances}",
            )
            sim = make_diagram(scenario)
            context = sim.diagram.CreateDefaultContext()
            context.SetTime(2.0)
            imu = sim.diagram.GetSubsystemByName("imu")
            imu_context = imu.GetMyContextFromRoot(context)
            wxyz = imu.orientation_output.Eval(imu_context)
            yaw = RollPitchYaw(Quaternion(wxyz / np.linalg.norm(wxyz))).yaw_angle()
            return (
                imu.angular_velocity_output.Eval(imu_context).copy(),
                imu.acceleration_output.Eval(imu_context).copy(),
                yaw,
            )

        rates, acceleration, yaw = imu_readings("[]")
        biased_rates, biased_acceleration, biased_yaw = imu_readings(
            "[!SensorBias {sensor: gyroscope, bias: [0.01, 0.0, 0.02]}, "
            "!SensorBias {sensor: accelerometer, bias: [0.0, 0.3, 0.0]}]"
        )
        assert_allclose(biased_rates - rates, [0.01, 0.0, 0.02], atol=1e-12)
        assert_allclose(biased_acceleration - acceleration, [0.0, 0.3, 0.0], atol=1e-12)
        self.assertAlmostEqual(biased_yaw - yaw, 0.02 * 2.0, places=9)

    @pytest.mark.slow
    def test_an_mpc_that_stays_down_hands_over_to_the_safe_stand(self):
        from quad_drake.simulation.runner import RunOptions, run_scenario

        scenario = load_scenario(
            scenario_name="trot_flat",
            scenario_text="disturbances: [!SolverFailure {component: mpc, start_time: 2.5, "
            "duration: 5.0}]",
        )
        report = run_scenario(scenario, "trot_flat", RunOptions(duration=4.5))
        self.assertFalse(report["fell"])
        (stand,) = [f for f in report["fallbacks"] if f["component"] == "safe_stand"]
        self.assertEqual(stand["cause"], "mpc")
        bound = scenario.controller.safe_stand.max_solver_outage
        self.assertGreater(stand["outage_s"], bound)
        self.assertLess(stand["time_s"], 2.5 + bound + 0.05)
        # Standing still at the end: the base's height near the stance's, no drift.
        self.assertGreater(report["final_base_position_W"][2], 0.2)
        self.assertTrue(any(f["component"] == "mpc" for f in report["fallbacks"]))
