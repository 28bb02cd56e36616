"""apps/robustness.py's matrix: each push case's trial is the trot with a push of the
impulse asked for, at phases spread over a cycle; the summary counts survivals with
Wilson intervals; the app runs a small matrix end to end."""

import json
import tempfile
import unittest
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from quad_drake.analysis import robustness
from quad_drake.scenario import load_scenario
from quad_drake.simulation.disturbances import Payload, Push
from tests.apps import run_app


class TestMatrix(unittest.TestCase):
    def test_push_cases_carry_their_impulse(self):
        lateral, *_ = robustness.cases([8.0])
        scenario = load_scenario(
            scenario_name=robustness.SCENARIO, scenario_text=lateral.scenario_text(3.1)
        )
        (push,) = scenario.disturbances
        self.assertIsInstance(push, Push)
        self.assertAlmostEqual(push.impulse, 8.0)
        assert_allclose(push.force, [0.0, 80.0, 0.0])
        self.assertAlmostEqual(push.start_time, 3.1)
        self.assertAlmostEqual(scenario.duration, 3.1 + robustness.SETTLE_TIME)

    def test_other_cases(self):
        named = {case.name: case for case in robustness.cases([4.0])}
        payload = named["payload 3 kg, 5 cm off centre"]
        friction = named["friction 0.4"]
        dropout = named["FR foot sensor lost for 0.2 s"]
        loaded = load_scenario(
            scenario_name=robustness.SCENARIO, scenario_text=dropout.scenario_text(3.2)
        )
        self.assertEqual(loaded.disturbances[0].start_time, 3.2)
        self.assertEqual(loaded.disturbances[0].legs, ["FR"])
        rough = named["rough ground, cells up to 3 cm"]
        seeds = {
            load_scenario(
                scenario_name=robustness.SCENARIO, scenario_text=rough.scenario_text(3.0, k)
            ).terrain.seed
            for k in range(3)
        }
        self.assertEqual(seeds, {0, 1, 2})
        loaded = load_scenario(
            scenario_name=robustness.SCENARIO, scenario_text=payload.scenario_text(3.0)
        )
        self.assertIsInstance(loaded.disturbances[0], Payload)
        loaded = load_scenario(
            scenario_name=robustness.SCENARIO, scenario_text=friction.scenario_text(3.0)
        )
        self.assertEqual(loaded.friction, 0.4)

    def test_climb_and_fault_cases(self):
        named = {case.name: case for case in robustness.cases([4.0], [8.0])}
        stairs = named["forward push 8 N s on the stairs"]
        loaded = load_scenario(
            scenario_name=stairs.scenario, scenario_text=stairs.scenario_text(6.1)
        )
        self.assertEqual(stairs.scenario, robustness.STAIRS)
        assert_allclose(loaded.disturbances[0].force, [80.0, 0.0, 0.0])
        climb = named["payload 3 kg, 5 cm off centre, climbing (to the top)"]
        full = load_scenario(scenario_name=climb.scenario)
        loaded = load_scenario(scenario_name=climb.scenario, scenario_text=climb.scenario_text(6.0))
        self.assertEqual(loaded.duration, full.duration)  # to the top, not 2.5 s
        failure = named["WBIC solver failed for 0.3 s"]
        loaded = load_scenario(
            scenario_name=failure.scenario, scenario_text=failure.scenario_text(3.2)
        )
        (injected,) = loaded.disturbances
        self.assertEqual(
            (injected.component, injected.start_time, injected.duration), ("wbic", 3.2, 0.3)
        )

    def test_phases_cover_one_cycle(self):
        starts = robustness.push_starts(10, 0.3)
        assert_allclose(starts, 3.0 + 0.03 * np.arange(10))

    def test_summary_counts_and_intervals(self):
        results = [
            {"case": "a", "impulse_Ns": 4.0, "direction": "lateral", "survived": s}
            for s in (True, True, False, True)
        ] + [{"case": "b", "impulse_Ns": None, "direction": None, "survived": False}]
        a, b = robustness.summarize(results)
        self.assertEqual((a["trials"], a["survived"]), (4, 3))
        self.assertAlmostEqual(a["survival_rate"], 0.75)
        low, high = a["survival_ci95"]
        self.assertTrue(low < 0.75 < high)
        self.assertEqual((b["trials"], b["survived"]), (1, 0))
        self.assertIn("| a | 3/4 = 75 %", robustness.markdown([a, b]))


class TestApp(unittest.TestCase):
    def test_bad_input_exits_2(self):
        result = run_app("robustness", "--impulses", "0,4", "--out", "/tmp", timeout=60)
        self.assertEqual(result.returncode, 2)
        self.assertIn("--impulses", result.stderr)

    @pytest.mark.slow
    def test_small_matrix(self):
        with tempfile.TemporaryDirectory() as out:
            result = run_app(
                "robustness",
                "--impulses",
                "4",
                "--stairs-impulses",
                "",
                "--only",
                "push,MPC solver failed for 1 s",
                "--phases",
                "1",
                "--out",
                out,
                timeout=600,
            )
            self.assertEqual(result.returncode, 0, result.stdout + result.stderr)
            written = json.loads((Path(out) / "results.json").read_text())
            # lateral, forward, the MPC down for 1 s (a safe stand)
            self.assertEqual(len(written["trials"]), 3)
            (down,) = [t for t in written["trials"] if t["case"].startswith("MPC")]
            self.assertTrue(down["survived"])
            self.assertIsNotNone(down["safe_stand_time_s"])
            self.assertTrue((Path(out) / "survival.png").exists())
            self.assertTrue(written["summary"][0]["survived"] == 1)  # 4 N s is a nudge
