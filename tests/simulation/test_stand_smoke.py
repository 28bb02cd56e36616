"""Smoke tests: each stand scenario for 3 s, judged by the report (no fall, height held)."""

import unittest

import pytest

from quad_drake.scenario import load_scenario
from quad_drake.simulation.runner import RunOptions, run_scenario

DURATION_S = 3.0


def _run(name, text=""):
    scenario = load_scenario(scenario_name=name, scenario_text=text)
    return run_scenario(scenario, name, RunOptions(duration=DURATION_S))


class TestStandSmoke(unittest.TestCase):
    @pytest.mark.slow
    def test_stand_flat_holds_nominal_height(self):
        """On flat ground the A1 rises and holds its nominal height within 1 cm."""
        report = _run("stand")
        self.assertFalse(report["fell"], report["fall_reason"])
        self.assertAlmostEqual(report["sim_time_s"], DURATION_S, places=2)
        self.assertLess(report["base_height_rms_error_m"], 0.01)
        self.assertLess(report["base_height_above_terrain_rms_error_m"], 0.01)
        self.assertLess(report["pitch_rms_error_rad"], 0.02)
        self.assertLess(report["roll_rms_error_rad"], 0.02)
        self.assertTrue(report["success"])
        for system in ("stand_controller", "motor_drivers", "fall_monitor"):
            self.assertGreater(report["timing"][system]["count"], 0, system)

    @pytest.mark.slow
    def test_stand_on_step_does_not_fall(self):
        """With the front-right foot on a 10 cm block the robot stands up level."""
        report = _run("stand_on_step")
        self.assertFalse(report["fell"], report["fall_reason"])
        self.assertLess(report["base_height_rms_error_m"], 0.01)
        self.assertLess(report["roll_rms_error_rad"], 0.05)

    @pytest.mark.slow
    def test_stand_go1_without_code_change(self):
        """The same scenario with the Go1 stands at the Go1's own nominal height."""
        report = _run("stand", "robot: {name: go1}")
        self.assertEqual(report["robot"], "go1")
        self.assertFalse(report["fell"], report["fall_reason"])
        self.assertLess(report["base_height_rms_error_m"], 0.01)

    @pytest.mark.slow
    def test_fall_is_detected(self):
        """Motors without stiffness or weight support cannot hold the robot: the monitor
        reports the fall."""
        report = _run("stand", "actuators: {torque_limit_fraction: 0.05}")
        self.assertTrue(report["fell"])
        self.assertIsNotNone(report["fall_reason"])
        self.assertFalse(report["success"])
        self.assertLess(report["fall_time_s"], DURATION_S)


class TestPlantMassScale(unittest.TestCase):
    def test_scales_the_simulated_robot_only(self):
        """plant_mass_scale changes the plant's mass, not the controller's model."""
        from quad_drake.simulation.diagram_builder import make_diagram
        from quad_drake.simulation.runner import prepare_simulator

        scenario = load_scenario(scenario_name="stand", scenario_text="plant_mass_scale: 1.1")
        sim = make_diagram(scenario)
        simulator = prepare_simulator(scenario, sim)
        plant_context = sim.plant.GetMyContextFromRoot(simulator.get_context())
        self.assertAlmostEqual(
            sim.plant.CalcTotalMass(plant_context, [sim.model_instance]),
            1.1 * sim.robot.mass,
            places=9,
        )
        self.assertAlmostEqual(sim.robot.mass, 13.741, places=3)
