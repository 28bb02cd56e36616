"""apps/trace.py: rows over the asked window, the joint-limit list, one-line errors."""

import unittest

import pytest

from tests.apps import run_app


def _trace(*args):
    return run_app("trace", *args, timeout=300)


class TestTraceCli(unittest.TestCase):
    @pytest.mark.slow
    def test_rows_cover_the_window_and_the_feet_are_on_the_ground(self):
        result = _trace(
            "--scenario",
            "trot_flat",
            "--duration",
            "1.0",
            "--from",
            "0.5",
            "--to",
            "0.6",
            "--every",
            "0.05",
            "--quiet",
        )
        self.assertEqual(result.returncode, 0, result.stderr)
        lines = result.stdout.splitlines()
        rows = [line for line in lines if line[:6].strip().replace(".", "").isdigit()]
        self.assertEqual([row.split()[0] for row in rows], ["0.50", "0.55", "0.60"])
        for row in rows:
            legs = row.split("|")[1:5]
            self.assertEqual(len(legs), 4)
            for leg in legs:
                contact, _x, sole, force, _to = leg.split()
                # Standing before the trot starts: planned and sensed in contact, the sole
                # on the flat ground (within 5 mm), loaded.
                self.assertEqual(contact, "11")
                self.assertLess(abs(float(sole)), 0.5)
                self.assertGreater(float(force), 10)
        self.assertTrue(any(line.startswith("joints at a position limit") for line in lines))
        self.assertTrue(lines[-1].startswith("SUCCESS") or lines[-1].startswith("FELL"))

    @pytest.mark.slow
    def test_bad_window_exits_2_in_one_line(self):
        for args, name in (
            (("--from", "0.6", "--to", "0.5"), "--to"),
            (("--every", "0"), "--every"),
            (("--from", "-1"), "--from"),
        ):
            with self.subTest(args=args):
                result = _trace("--scenario", "trot_flat", "--duration", "1.0", *args)
                self.assertEqual(result.returncode, 2)
                self.assertIn(name, result.stderr)
                self.assertNotIn("Traceback", result.stderr)
                self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)


if __name__ == "__main__":
    unittest.main()
