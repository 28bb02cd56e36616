"""Progress: a run without a terminal writes a line every 10 % of its simulated time; a
batch's line counts trials, successes and the time left."""

import contextlib
import io
import unittest

from quad_drake.analysis.progress import batch_progress
from quad_drake.simulation import runner


class TestProgress(unittest.TestCase):
    def test_lines_every_tenth_of_the_simulated_time(self):
        stream = io.StringIO()
        with contextlib.redirect_stderr(stream):
            progress = runner._Progress(10.0, "lines")
            for step in range(1, 101):
                progress.update(0.1 * step)
            progress.update(10.0, final=True)
        lines = stream.getvalue().splitlines()
        self.assertEqual(len(lines), 10)
        self.assertTrue(lines[0].startswith("progress: 1.0/10.0 s simulated (10 %)"), lines[0])
        self.assertIn("(100 %)", lines[-1])

    def test_modes(self):
        self.assertEqual(runner.progress_mode(quiet=True), "off")
        self.assertEqual(runner.progress_mode(quiet=False, stream=io.StringIO()), "lines")
        stream = io.StringIO()
        with contextlib.redirect_stderr(stream):
            runner._Progress(1.0, "off").update(1.0, final=True)
        self.assertEqual(stream.getvalue(), "")

    def test_batch_progress(self):
        self.assertEqual(
            batch_progress(done=4, total=10, succeeded=3, elapsed=40.0),
            "4/10 done, 3/4 succeeded (75 %), ETA 1:00",
        )
