"""apps/identify_heuristics.py (quad_drake.analysis.heuristics_fit): the least-squares fit,
the written YAML and the CLI contract."""

import json
import math
import tempfile
import unittest
from pathlib import Path

import numpy as np
import pytest

from quad_drake.analysis.heuristics_fit import heuristics_yaml_text, identify_heuristics
from quad_drake.analysis.statistics import fit_line
from quad_drake.apps.identify_heuristics import join_negative_lists, output_paths
from tests.apps import run_app


def _app(*args, timeout=60):
    return run_app("identify_heuristics", *args, timeout=timeout)


def _samples(axis, speeds, angles, fell=()):
    angle = "pitch" if axis == "x" else "roll"
    other = "roll" if axis == "x" else "pitch"
    return [
        {"axis": axis, "speed": float(s), angle: float(a), other: 0.0, "fell": float(s) in fell}
        for s, a in zip(speeds, angles)
    ]


class TestFitLine(unittest.TestCase):
    def test_recovers_known_coefficients_from_noisy_data(self):
        rng = np.random.default_rng(3)
        x = np.repeat(np.linspace(0.0, 0.8, 5), 4)
        y = 0.072 * x + 0.047 + rng.normal(0.0, 0.001, x.size)
        slope, intercept, r_squared = fit_line(x, y)
        self.assertAlmostEqual(slope, 0.072, delta=0.003)
        self.assertAlmostEqual(intercept, 0.047, delta=0.0015)
        self.assertGreater(r_squared, 0.98)
        self.assertLessEqual(r_squared, 1.0)

    def test_exact_line(self):
        slope, intercept, r_squared = fit_line([-0.3, 0.0, 0.3], [0.099, 0.0, -0.099])
        self.assertAlmostEqual(slope, -0.33)
        self.assertAlmostEqual(intercept, 0.0)
        self.assertAlmostEqual(r_squared, 1.0)

    def test_pure_noise_has_low_r_squared(self):
        rng = np.random.default_rng(4)
        x = np.linspace(-0.3, 0.3, 200)
        _, _, r_squared = fit_line(x, rng.normal(0.0, 0.01, x.size))
        self.assertLess(r_squared, 0.1)

    def test_needs_two_distinct_speeds(self):
        with self.assertRaises(ValueError):
            fit_line([0.2, 0.2], [0.01, 0.02])
        with self.assertRaises(ValueError):
            fit_line([0.0, 0.2], [0.01, math.nan])


class TestIdentify(unittest.TestCase):
    def test_both_experiments_and_falls_skipped(self):
        vx = [0.0, 0.2, 0.4, 0.6, 0.8]
        vy = [-0.3, -0.15, 0.0, 0.15, 0.3]
        samples = (
            _samples("x", vx, [0.072 * v + 0.047 for v in vx])
            # runs that fell: their (absurd) angles must not enter the fit
            + _samples("x", [1.0], [1.0], fell=(1.0,))
            + _samples("y", vy + [0.45], [-0.33 * v + 0.00027 for v in vy] + [0.9], fell=(0.45,))
        )
        fit = identify_heuristics(samples)
        # The fit recovers the drift; the coefficients written are the correction that
        # cancels it (its negative).
        self.assertAlmostEqual(fit["x"]["slope"], 0.072)
        self.assertAlmostEqual(fit["x"]["intercept"], 0.047)
        h = fit["heuristics"]
        self.assertAlmostEqual(h["k_vx"], -0.072)
        self.assertAlmostEqual(h["k_ox"], -0.047)
        self.assertAlmostEqual(h["k_vy"], 0.33)
        self.assertAlmostEqual(h["k_oy"], -0.00027)
        self.assertAlmostEqual(fit["x"]["r_squared"], 1.0)
        self.assertEqual(fit["x"]["skipped"], [1.0])
        self.assertEqual(fit["y"]["skipped"], [0.45])
        self.assertEqual(fit["y"]["speeds"], vy)

    def test_an_experiment_without_two_usable_speeds_is_not_identified(self):
        samples = _samples("x", [0.0, 0.4], [0.0, 0.02]) + _samples(
            "y", [0.0, 0.3], [0.0, 0.5], fell=(0.3,)
        )
        fit = identify_heuristics(samples)
        self.assertTrue(fit["x"]["identified"])
        self.assertFalse(fit["y"]["identified"])
        self.assertIn("two distinct speeds", fit["y"]["reason"])
        self.assertEqual(set(fit["heuristics"]), {"k_vx", "k_ox"})

    def test_written_yaml_is_the_controllers_heuristics_file(self):
        """The file loads as controller.heuristics through controller.heuristics_file (the
        default location, models/<robot>/heuristics.yaml, is read the same way)."""
        import tempfile

        from quad_drake.simulation.diagram_builder import load_heuristics

        vx, vy = [0.0, 0.4, 0.8], [-0.3, 0.0, 0.3]
        fit = identify_heuristics(
            _samples("x", vx, [0.16 * v + 0.01 for v in vx])
            + _samples("y", vy, [-0.56 * v - 0.004 for v in vy])
        )
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "h.yaml"
            path.write_text(
                heuristics_yaml_text(
                    fit=fit,
                    scenario_name="trot_flat",
                    robot="a1",
                    vx_speeds=vx,
                    vy_speeds=vy,
                    skipped=[],
                    command="python apps/identify_heuristics.py",
                    controller_note="WBIC",
                    plant_note="1 ms step, point contact, similar approximation",
                )
            )
            self.assertIn("R^2", path.read_text())
            self.assertIn(
                "# plant: 1 ms step, point contact, similar approximation", path.read_text()
            )
            heuristics = load_heuristics(str(path), robot_name="a1")
        self.assertAlmostEqual(heuristics.k_vx, -0.16, places=5)
        self.assertAlmostEqual(heuristics.k_ox, -0.01, places=5)
        self.assertAlmostEqual(heuristics.k_vy, 0.56, places=5)
        self.assertAlmostEqual(heuristics.k_oy, 0.004, places=5)


class TestCli(unittest.TestCase):
    @pytest.mark.slow
    def test_bad_input_exits_2_naming_the_flag(self):
        for args, flag in (
            (["--vx", "0,fast"], "--vx"),
            (["--vy", "0,9"], "--vy"),
            (["--vx", "0.3"], "--vx"),
            (["--duration", "3", "--settle", "2"], "--duration"),
            (["--scenario", "stairs_blind_15cm"], "--scenario"),
            (["--scenario-text", "controller: {wbic: maybe}"], "controller.wbic"),
            (["--write-model"], "--write-model"),
        ):
            with self.subTest(args=args):
                result = _app(*args, "--out", "/tmp/identify_heuristics_never_written.yaml")
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertIn(flag, result.stderr)
                self.assertNotIn("Traceback", result.stderr)
                self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)

    def test_default_output_is_outside_the_tracked_files(self):
        """By default the fit goes under out/ (gitignored); only --write-model writes the
        controller's models/<robot>/heuristics.yaml."""
        from quad_drake import MODELS_DIR

        yaml_path, samples_path = output_paths("go1")
        self.assertEqual(yaml_path, Path("out/heuristics/go1/heuristics.yaml"))
        self.assertEqual(samples_path, Path("out/heuristics/go1/heuristics.samples.json"))
        yaml_path, samples_path = output_paths("go1", write_model=True)
        self.assertEqual(yaml_path, MODELS_DIR / "go1" / "heuristics.yaml")
        self.assertEqual(samples_path, Path("out/heuristics/go1/heuristics.samples.json"))
        yaml_path, samples_path = output_paths("go1", out=Path("/tmp/h.yaml"))
        self.assertEqual(
            (yaml_path, samples_path), (Path("/tmp/h.yaml"), Path("/tmp/h.samples.json"))
        )

    def test_negative_speed_lists_are_values_not_options(self):
        self.assertEqual(
            join_negative_lists(["--vy", "-0.3,0.3", "--vx", "0,1"]),
            ["--vy=-0.3,0.3", "--vx", "0,1"],
        )
        self.assertEqual(
            join_negative_lists(["--vy", "", "--out", "f"]), ["--vy", "", "--out", "f"]
        )

    @pytest.mark.slow
    def test_short_real_run(self):
        """Two X speeds, 2.5 s each (about 5 s wall on two cores): the files are written."""
        with tempfile.TemporaryDirectory() as out:
            path = Path(out) / "h.yaml"
            result = _app(
                "--vx",
                "0,0.4",
                "--vy",
                "",
                "--duration",
                "2.5",
                "--settle",
                "0.5",
                "--out",
                str(path),
                timeout=120,
            )
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertIn("k_vx", result.stdout)
            self.assertIn("k_vx:", path.read_text())
            data = json.loads(path.with_name("h.samples.json").read_text())
            self.assertEqual([s["speed"] for s in data["samples"]], [0.0, 0.4])
            for sample in data["samples"]:
                self.assertFalse(sample["fell"])
                self.assertGreater(sample["n"], 10)
                self.assertAlmostEqual(sample["reference_pitch"], 0.0, places=6)


if __name__ == "__main__":
    unittest.main()
