"""apps/sweep.py (quad_drake.analysis.sweep_*): the paired, seeded plan; the per-config
scenarios; the summary; the CLI."""

import csv
import json
import tempfile
import unittest
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from quad_drake.analysis.statistics import wilson_interval
from quad_drake.analysis.sweep_outputs import trial_file_name
from quad_drake.analysis.sweep_plan import (
    DEFAULT_STAIRS_DURATION,
    MODIFICATION_KEYS,
    height_key,
    prepare_base,
    trial_plan,
    trial_scenario_text,
)
from quad_drake.analysis.sweep_summary import markdown_table, summarize
from tests.apps import run_app


def _app(*args, timeout=60):
    return run_app("sweep", *args, timeout=timeout)


class TestTrialPlan(unittest.TestCase):
    def plan(self, **overrides):
        kwargs = dict(seed=3, trials=4, step_heights=[0.10, 0.15], configs=["baseline", "modified"])
        kwargs.update(overrides)
        return trial_plan(**kwargs)

    def test_deterministic(self):
        self.assertEqual(self.plan(), self.plan())
        self.assertNotEqual(self.plan(), self.plan(seed=4))

    def test_size_and_order(self):
        rows = self.plan()
        self.assertEqual(len(rows), 2 * 2 * 4)
        self.assertEqual([r["config"] for r in rows[:8]], ["baseline"] * 8)
        self.assertEqual({r["trial"] for r in rows}, set(range(4)))

    def test_paired_across_configs(self):
        rows = self.plan()
        draws = [k for k in rows[0] if k != "config"]
        by_key = {}
        for row in rows:
            by_key.setdefault((row["step_height"], row["trial"]), []).append(row)
        for pair in by_key.values():
            self.assertEqual(len(pair), 2)
            self.assertEqual({k: pair[0][k] for k in draws}, {k: pair[1][k] for k in draws})
        # Trials differ from each other.
        self.assertEqual(len({r["vx"] for r in rows}), 8)

    def test_independent_of_other_heights_and_configs(self):
        alone = self.plan(step_heights=[0.15], configs=["modified"])
        full = [r for r in self.plan() if r["step_height"] == 0.15 and r["config"] == "modified"]
        self.assertEqual(alone, full)

    def test_ranges(self):
        for row in self.plan(trials=50):
            self.assertLessEqual(abs(row["start_dx"]), 0.05)
            self.assertLessEqual(abs(row["start_dy"]), 0.05)
            self.assertLessEqual(abs(row["yaw_offset_deg"]), 5.0)
            self.assertTrue(0.2 <= row["vx"] <= 0.4)
            self.assertTrue(0.6 <= row["friction"] <= 1.0)
            self.assertTrue(0.9 <= row["mass_factor"] <= 1.1)
            self.assertTrue(row["mass_applied"])

    def test_irregular_flights(self):
        regular = self.plan(trials=20)
        irregular = self.plan(trials=20, irregular_steps=5)
        for plain, row in zip(regular, irregular):
            # The other draws are the regular plan's.
            self.assertEqual(
                {k: v for k, v in plain.items() if k not in ("rises", "treads")},
                {k: v for k, v in row.items() if k not in ("rises", "treads")},
            )
            self.assertEqual((plain["rises"], plain["treads"]), ("", ""))
            rises = np.array(row["rises"].split(";"), dtype=float)
            treads = np.array(row["treads"].split(";"), dtype=float)
            self.assertEqual((len(rises), len(treads)), (5, 4))
            self.assertTrue(np.all(np.abs(rises - row["step_height"]) <= 0.02 + 1e-4))
            self.assertTrue(np.all((treads >= 0.26 - 1e-4) & (treads <= 0.32 + 1e-4)))
        # Each trial its own flight.
        self.assertEqual(len({row["treads"] for row in irregular}), len(irregular) // 2)


class TestTrialScenario(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        from quad_drake.common.config_loading import dump_typed
        from quad_drake.scenario import load_scenario

        cls.loaded = load_scenario(scenario_name="stairs_blind_15cm")
        cls.base_yaml = dump_typed(prepare_base(cls.loaded, duration=12.0))
        cls.rows = trial_plan(
            seed=0, trials=1, step_heights=[0.12], configs=["baseline", "modified"]
        )

    def scenario(self, row):
        from quad_drake.scenario import load_scenario

        text = trial_scenario_text(row, self.base_yaml)
        return load_scenario(scenario_name="stairs_blind_15cm", scenario_text=text)

    def test_controller_keys(self):
        # Baseline: every paper modification off (and controller.baseline on); modified:
        # the scenario's own controller.
        for row in self.rows:
            scenario = self.scenario(row)
            resolved = scenario.controller.resolved()
            if row["config"] == "baseline":
                self.assertTrue(scenario.controller.baseline)
                for key in MODIFICATION_KEYS:
                    self.assertIs(getattr(resolved, key), False, key)
                # MIT's footholds: under the shoulders, at the stance feet's mean height.
                self.assertEqual(resolved.footstep.foothold_height, "stance_mean")
            else:
                self.assertFalse(scenario.controller.baseline)
                self.assertEqual(resolved.early_contact, self.loaded.controller.early_contact)
                self.assertEqual(resolved.walking_plane, self.loaded.controller.walking_plane)
            self.assertEqual(scenario.controller.mode, "locomotion")

    def test_forced_command_and_draws(self):
        from quad_drake.planning.commands import ConstantVelocity

        row = self.rows[0]
        scenario = self.scenario(row)
        self.assertIsInstance(scenario.command, ConstantVelocity)
        self.assertAlmostEqual(scenario.command.vx, row["vx"])
        self.assertEqual((scenario.command.vy, scenario.command.wz), (0.0, 0.0))
        self.assertAlmostEqual(scenario.terrain.step_height, 0.12)
        self.assertEqual(scenario.terrain.step_heights, [])
        self.assertAlmostEqual(scenario.friction, row["friction"])
        self.assertAlmostEqual(scenario.plant_mass_scale, row["mass_factor"])
        self.assertAlmostEqual(
            scenario.initial_state.x, self.loaded.initial_state.x + row["start_dx"]
        )
        self.assertAlmostEqual(scenario.initial_state.yaw_deg, row["yaw_offset_deg"])
        self.assertEqual(scenario.seed, row["trial_seed"])
        self.assertEqual(scenario.duration, 12.0)
        self.assertTrue(scenario.stop_on_fall)

    def test_irregular_flight_in_the_terrain(self):
        (row,) = trial_plan(
            seed=0, trials=1, step_heights=[0.15], configs=["modified"], irregular_steps=5
        )
        terrain = self.scenario(row).terrain
        assert_allclose(terrain.rises(), np.array(row["rises"].split(";"), dtype=float))
        assert_allclose(terrain.treads(), np.array(row["treads"].split(";"), dtype=float))
        assert_allclose(np.diff(terrain.edges_u()), np.array(row["treads"].split(";"), dtype=float))

    def test_default_duration_for_forced_locomotion(self):
        self.assertEqual(prepare_base(self.loaded).duration, DEFAULT_STAIRS_DURATION)


class TestSummarize(unittest.TestCase):
    def test_arithmetic(self):
        def row(config, h, success, fell, steps=0, error=None):
            return {
                "config": config,
                "step_height": h,
                "success": success,
                "fell": fell,
                "steps_climbed": steps,
                "error": error,
            }

        rows = [
            row("baseline", 0.1, True, False, 5),
            row("baseline", 0.1, False, True, 2),
            row("baseline", 0.1, False, False, 1),
            row("baseline", 0.1, True, False, 5),
            row("modified", 0.1, True, False, 5),
            row("modified", 0.15, False, False, 0, error="boom"),
        ]
        summary = summarize(rows)
        cell = summary["baseline"]["0.10"]
        self.assertEqual(
            (cell["trials"], cell["successes"], cell["falls"], cell["errors"]), (4, 2, 1, 0)
        )
        self.assertAlmostEqual(cell["success_rate"], 0.5)
        self.assertAlmostEqual(cell["mean_steps_climbed"], 13 / 4)
        self.assertEqual(summary["modified"]["0.10"]["success_rate"], 1.0)
        self.assertEqual(summary["modified"]["0.15"]["errors"], 1)
        self.assertEqual(summary["modified"]["0.15"]["success_rate"], 0.0)
        table = markdown_table(summary)
        assert_allclose(cell["success_rate_ci95"], [0.150, 0.850], atol=1e-3)
        self.assertIn(
            "| 0.10 | 2/4 = 50 % [15-85 %] (1 falls) | 1/1 = 100 % [21-100 %] (0 falls) |", table
        )
        self.assertIn("| 0.15 | - |", table)

    def test_fall_causes(self):
        reasons = [
            "FR_thigh touched the terrain",
            "FR_thigh_shoulder touched the terrain",
            "trunk touched the terrain",
            "base 0.110 m above the terrain, below 0.12 m",
            "FL_hip touched the terrain",
            "roll 63 deg beyond +-60",
        ]
        rows = [
            {
                "config": "modified",
                "step_height": 0.18,
                "success": False,
                "fell": True,
                "fall_reason": reason,
                "steps_climbed": 2,
                "error": None,
            }
            for reason in reasons
        ]
        rows.append(
            {
                "config": "modified",
                "step_height": 0.18,
                "success": True,
                "fell": False,
                "fall_reason": None,
                "steps_climbed": 4,
                "error": None,
            }
        )
        cell = summarize(rows)["modified"]["0.18"]
        self.assertEqual(cell["falls"], 6)
        self.assertEqual(
            cell["fall_causes"],
            {"FR leg": 2, "FL leg": 1, "base too low": 1, "roll": 1, "trunk": 1},
        )
        self.assertEqual(sum(cell["fall_causes"].values()), cell["falls"])
        self.assertIn(
            "Falls by cause, modified: FR leg 2, FL leg 1, base too low 1, roll 1, trunk 1.",
            markdown_table(summarize(rows)),
        )
        from quad_drake.monitoring.fall_monitor import fall_cause

        self.assertEqual(fall_cause("pitch -61 deg beyond +-60"), "pitch")
        self.assertEqual(fall_cause("something new"), "something new")

    def test_wilson_interval(self):
        # 0/10: the textbook 95 % Wilson interval is [0, 0.278] (the normal one is empty).
        assert_allclose(wilson_interval(0, 10), [0.0, 0.2775], atol=1e-4)
        for successes, trials in ((3, 20), (16, 20), (23, 40), (40, 40)):
            low, high = wilson_interval(successes, trials)
            self.assertLessEqual(low, successes / trials)
            self.assertGreaterEqual(high, successes / trials)
            # Symmetric in successes and failures.
            assert_allclose(
                wilson_interval(trials - successes, trials), [1.0 - high, 1.0 - low], atol=1e-12
            )
        # Twice the trials at the same rate: a narrower interval.
        self.assertLess(np.diff(wilson_interval(20, 40)), np.diff(wilson_interval(10, 20)))

    def test_height_key(self):
        self.assertEqual(height_key(0.1), "0.10")
        self.assertEqual(height_key(0.125), "0.125")


class TestCli(unittest.TestCase):
    def assert_error(self, flag, *args):
        result = _app("--out", tempfile.mkdtemp(), *args)
        self.assertEqual(result.returncode, 2, result.stderr)
        lines = result.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        self.assertIn(flag, lines[0])

    @pytest.mark.slow
    def test_errors_name_the_flag(self):
        self.assert_error("--configs", "--configs", "baseline,fancy")
        self.assert_error("--step-heights", "--step-heights", "0.1,abc")
        self.assert_error("--step-heights", "--step-heights", "0.9")
        self.assert_error("--trials", "--trials", "0")
        self.assert_error("--workers", "--workers", "0")
        self.assert_error("--scenario", "--scenario", "trot_flat")

    @pytest.mark.slow
    def test_tiny_real_sweep(self):
        with tempfile.TemporaryDirectory() as out:
            result = _app(
                "--step-heights",
                "0.10",
                "--trials",
                "1",
                "--configs",
                "baseline,modified",
                "--duration",
                "2",
                "--workers",
                "2",
                "--out",
                out,
                timeout=120,
            )
            self.assertEqual(result.returncode, 0, result.stderr)
            out = Path(out)
            for name in ("results.json", "trials.csv", "table.md", "success_rate.png"):
                self.assertTrue((out / name).stat().st_size > 0, name)
                self.assertTrue(
                    (out / name).with_name(Path(name).stem + ".scenario.yaml").exists(), name
                )
            results = json.loads((out / "results.json").read_text())
            self.assertEqual(set(results), {"baseline", "modified"})
            self.assertEqual(results["baseline"]["0.10"]["trials"], 1)
            with open(out / "trials.csv") as stream:
                rows = list(csv.DictReader(stream))
            self.assertEqual(len(rows), 2)
            self.assertEqual(rows[0]["mass_applied"], "True")
            self.assertEqual(rows[0]["vx"], rows[1]["vx"])  # paired
            self.assertEqual(float(rows[0]["sim_time"]), 2.0)
            # Each trial's own scenario, loadable by name: it is the trial's draw.
            from quad_drake.scenario import load_scenario

            for row in rows:
                trial = load_scenario(
                    scenario_name="trial", scenario_file=str(out / "trials" / trial_file_name(row))
                )
                self.assertAlmostEqual(trial.command.vx, float(row["vx"]))
                self.assertAlmostEqual(trial.friction, float(row["friction"]))
                self.assertAlmostEqual(trial.terrain.step_height, 0.10)
                self.assertEqual(trial.controller.baseline, row["config"] == "baseline")


if __name__ == "__main__":
    unittest.main()


class TestRayBackend(unittest.TestCase):
    @pytest.mark.slow
    def test_ray_matches_the_pool_trial_by_trial(self):
        def trials(*backend):
            with tempfile.TemporaryDirectory() as out:
                result = _app(
                    *"--step-heights 0.15 --trials 4 --configs modified --duration 3".split(),
                    *("--workers", "2", *backend, "--out", out),
                    timeout=900,
                )
                self.assertEqual(result.returncode, 0, result.stderr)
                with open(Path(out) / "trials.csv") as stream:
                    return list(csv.DictReader(stream))

        pool, ray = trials(), trials("--backend", "ray")
        self.assertEqual(len(pool), 4)
        for a, b in zip(pool, ray, strict=True):
            for key in ("trial", "success", "fell", "fall_reason", "steps_climbed", "sim_time"):
                self.assertEqual(a[key], b[key], key)
            self.assertEqual(a["distance"], b["distance"])  # the same simulation, bit for bit
        self.assertGreater(max(float(row["distance"]) for row in pool), 0.1)

    def test_bad_backend_flags(self):
        result = _app("--out", tempfile.mkdtemp(), "--backend", "slurm", timeout=60)
        self.assertEqual(result.returncode, 2)
        self.assertIn("--backend", result.stderr)
        result = _app("--out", tempfile.mkdtemp(), "--address", "auto", timeout=60)
        self.assertEqual(result.returncode, 2)
        self.assertIn("--address", result.stderr)
