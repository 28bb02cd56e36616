"""apps/sweep_diff.py (quad_drake.analysis.paired_sweeps): the paired comparison of two
sweeps of the same trials."""

import csv
import tempfile
import unittest
from pathlib import Path

import pytest

from quad_drake.analysis.paired_sweeps import compare, comparison_markdown, read_trials
from quad_drake.analysis.statistics import mcnemar_exact
from quad_drake.analysis.sweep_outputs import OUTCOME_FIELDS
from quad_drake.analysis.sweep_plan import TRIAL_FIELDS, trial_plan
from tests.apps import run_app


def _write_sweep(folder: Path, outcomes, *, vx_shift=0.0):
    """A trials.csv of the real plan (trial_plan, seed 3) with the given per-trial
    (success, steps) outcomes."""
    plan = trial_plan(seed=3, trials=len(outcomes), step_heights=[0.15], configs=["modified"])
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "trials.csv", "w", newline="") as stream:
        writer = csv.DictWriter(
            stream, fieldnames=TRIAL_FIELDS + OUTCOME_FIELDS, extrasaction="ignore"
        )
        writer.writeheader()
        for row, (success, steps) in zip(plan, outcomes):
            writer.writerow(
                {
                    **row,
                    "vx": row["vx"] + vx_shift,
                    "success": success,
                    "fell": not success,
                    "steps_climbed": steps,
                }
            )
    return folder


class TestMcNemar(unittest.TestCase):
    def test_exact_values(self):
        # 5 : 0 discordant trials: 2 * (1/2)^5.
        self.assertAlmostEqual(mcnemar_exact(5, 0), 0.0625)
        self.assertAlmostEqual(mcnemar_exact(0, 5), 0.0625)
        # 9 : 7 (the foothold bound against the scenario, 80 perceptive trials at 15 cm).
        self.assertAlmostEqual(mcnemar_exact(9, 7), 0.8036, places=4)
        self.assertEqual(mcnemar_exact(0, 0), 1.0)
        self.assertEqual(mcnemar_exact(4, 4), 1.0)
        # More lopsided, smaller p.
        self.assertLess(mcnemar_exact(12, 1), mcnemar_exact(8, 1))

    def test_table_keeps_small_p_values(self):
        # 27 : 5 (the 0.35 s perceptive trot against the 0.5 s one) is p = 1.1e-4, which
        # two decimals would print as 0.00.
        row = {
            "step_height": 0.15,
            "trials": 80,
            "successes_a": 45,
            "successes_b": 67,
            "only_a": 5,
            "only_b": 27,
            "p_value": mcnemar_exact(5, 27),
            "mean_steps_difference": 0.96,
        }
        self.assertIn("| 1.1e-04 |", comparison_markdown([row], "a", "b"))
        self.assertIn("| 0.80 |", comparison_markdown([{**row, "p_value": 0.8036}], "a", "b"))


class TestCompare(unittest.TestCase):
    def test_counts_the_discordant_trials(self):
        with tempfile.TemporaryDirectory() as root:
            a = _write_sweep(Path(root) / "a", [(True, 5), (False, 2), (True, 5), (False, 1)])
            b = _write_sweep(Path(root) / "b", [(True, 5), (True, 5), (False, 3), (True, 5)])
            rows_a, _ = read_trials(a, None)
            rows_b, _ = read_trials(b, None)
            (row,) = compare(rows_a, rows_b)
            self.assertEqual(
                (
                    row["trials"],
                    row["successes_a"],
                    row["successes_b"],
                    row["only_a"],
                    row["only_b"],
                ),
                (4, 2, 3, 1, 2),
            )
            self.assertAlmostEqual(row["mean_steps_difference"], (0 + 3 - 2 + 4) / 4)
            self.assertAlmostEqual(row["p_value"], 1.0)

    @pytest.mark.slow
    def test_cli_refuses_other_trials(self):
        with tempfile.TemporaryDirectory() as root:
            a = _write_sweep(Path(root) / "a", [(True, 5), (False, 2)])
            b = _write_sweep(Path(root) / "b", [(True, 5), (False, 2)], vx_shift=0.01)
            result = run_app("sweep_diff", str(a), str(b))
            self.assertEqual(result.returncode, 2, result.stderr)
            lines = result.stderr.strip().splitlines()
            self.assertEqual(len(lines), 1, result.stderr)
            self.assertIn("vx", lines[0])
            missing = run_app("sweep_diff", str(a), str(Path(root) / "none"))
            self.assertEqual(missing.returncode, 2)
            self.assertIn("DIR_B", missing.stderr)
            same = run_app("sweep_diff", str(a), str(a))
            self.assertEqual(same.returncode, 0, same.stderr)
            self.assertIn("| 0.15 | 2 | 1 | 1 | 0 | 0 | 1.00 | +0.00 |", same.stdout)


if __name__ == "__main__":
    unittest.main()
