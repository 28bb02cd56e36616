"""The committed diagrams/ match what apps/export_diagram.py writes now."""

import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


class TestDiagramsFresh(unittest.TestCase):
    @pytest.mark.slow
    def test_committed_dot_files_are_fresh(self):
        """Every scenario has a .dot and .svg in diagrams/, and the .dot is up to date."""
        with tempfile.TemporaryDirectory() as out:
            subprocess.run(
                [sys.executable, str(ROOT / "apps" / "export_diagram.py"), "--out", out],
                check=True,
                capture_output=True,
                cwd=ROOT,
            )
            fresh = sorted(Path(out).glob("*.dot"))
            self.assertGreater(len(fresh), 0)
            for path in fresh:
                committed = ROOT / "diagrams" / path.name
                self.assertTrue(committed.exists(), f"missing {committed}")
                self.assertTrue(committed.with_suffix(".svg").exists())
                self.assertEqual(
                    committed.read_text(),
                    path.read_text(),
                    f"diagrams/{path.name} is stale: run python apps/export_diagram.py "
                    "--write-committed",
                )


class TestModelsFresh(unittest.TestCase):
    @pytest.mark.slow
    def test_models_match_example_robot_data(self):
        """models/<robot>/<robot>.urdf is what models/generate.py makes of the installed
        example-robot-data (it only compares text, so it needs no mesh tools)."""
        result = subprocess.run(
            [sys.executable, str(ROOT / "models" / "generate.py"), "--check"],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        self.assertEqual(result.returncode, 0, result.stdout + result.stderr)
