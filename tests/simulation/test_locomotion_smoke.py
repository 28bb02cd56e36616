"""Smoke tests: every locomotion scenario for a short time, judged by the report."""

import unittest

import pytest

from quad_drake.scenario import load_scenario
from quad_drake.simulation.runner import RunOptions, run_scenario

DURATION_S = 3.0
# The command starts at 1.5 s: 3 s covers the rise, the stand-to-trot switch and 1.5 s of
# commanded motion.
SCENARIOS = (
    "trot_flat",
    "trot_fast",
    "trot_lateral",
    "turn_in_place",
    "velocity_schedule",
    "trot_go1",
    "trot_go2",
)


class TestLocomotionSmoke(unittest.TestCase):
    @pytest.mark.slow
    def test_scenarios_do_not_fall(self):
        for name in SCENARIOS:
            with self.subTest(scenario=name):
                scenario = load_scenario(scenario_name=name)
                report = run_scenario(scenario, name, RunOptions(duration=DURATION_S))
                self.assertFalse(report["fell"], report["fall_reason"])
                self.assertEqual(report["mpc"]["failures"], 0)
                self.assertGreater(report["mpc"]["solves"], DURATION_S / 0.03)

    @pytest.mark.slow
    def test_trot_moves_forward_and_estimator_tracks(self):
        scenario = load_scenario(scenario_name="trot_flat")
        report = run_scenario(scenario, "trot_flat", RunOptions(duration=DURATION_S))
        # 0.5 m/s from 1.5 s (acceleration limited): well over 0.4 m by 3 s.
        self.assertGreater(report["final_base_position_W"][0], 0.4)
        self.assertLess(report["estimator"]["velocity_rms_mps"], 0.02)
        self.assertLess(report["estimator"]["height_rms_m"], 0.02)
        # Rolling feet modelled: the position does not drift (feet taken as still: 8 cm rms
        # over 5 s of this trot, 4 cm/s of velocity error).
        self.assertLess(report["estimator"]["position_rms_m"], 0.01)

    @pytest.mark.slow
    def test_weighing_a_lighter_robot(self):
        """A plant 10 % lighter than its model: weighed while it stands (controller.mass),
        to within 0.5 %, its trot keeps the height reference; unweighed, the model's
        gravity feed-forward lifts it (measured 10.9 mm rms over 5 s, against 1.3 mm)."""
        errors = {}
        for weighing in (True, False):
            scenario = load_scenario(
                scenario_name="trot_flat",
                scenario_text=(
                    f"{{plant_mass_scale: 0.9, controller: {{mass: {{enabled: "
                    f"{str(weighing).lower()}}}}}}}"
                ),
            )
            report = run_scenario(scenario, "trot_flat", RunOptions(duration=DURATION_S))
            self.assertFalse(report["fell"], report["fall_reason"])
            errors[weighing] = report["base_height_rms_error_m"]
            if weighing:
                self.assertAlmostEqual(report["estimator"]["mass_scale"], 0.9, delta=0.0045)
                self.assertEqual(report["estimator"]["plant_mass_scale"], 0.9)
            else:
                self.assertNotIn("mass_scale", report["estimator"])
        self.assertLess(errors[True], 0.003)
        self.assertGreater(errors[False], 2 * errors[True])

    @pytest.mark.slow
    def test_leg_controller_path_still_trots(self):
        """The J^T f leg controller (controller.wbic: false) stays working beside WBIC."""
        scenario = load_scenario(
            scenario_name="trot_flat", scenario_text="controller: {wbic: false}"
        )
        report = run_scenario(scenario, "trot_flat", RunOptions(duration=DURATION_S))
        self.assertFalse(report["fell"], report["fall_reason"])
        self.assertIn("leg_controller", report["timing"])
        self.assertNotIn("whole_body_controller", report["timing"])


class TestSeed(unittest.TestCase):
    @pytest.mark.slow
    def test_seed_drives_the_sensor_noise(self):
        """Same seed, same run; another seed, another run (the IMU and foot sensors are
        noisy, so the estimate differs)."""

        def run(seed):
            scenario = load_scenario(scenario_name="trot_flat", scenario_text=f"seed: {seed}")
            return run_scenario(scenario, "trot_flat", RunOptions(duration=2.0))

        first, again, other = run(1), run(1), run(2)
        self.assertEqual(first["final_base_position_W"], again["final_base_position_W"])
        self.assertEqual(first["estimator"], again["estimator"])
        self.assertNotEqual(first["estimator"], other["estimator"])
