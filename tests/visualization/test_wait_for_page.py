"""The teleop app starts on the page's Start button: wait_for_start returns once it is
clicked (the page has its controls), removes the button, or gives False at its timeout."""

import unittest

from quad_drake.visualization.meshcat_server import START_BUTTON, start_meshcat, wait_for_start


class _Meshcat:
    def __init__(self, clicks):
        self._clicks = list(clicks)
        self.buttons = []

    def AddButton(self, label, key):  # noqa: N802 - Drake's names
        self.buttons.append((label, key))

    def GetButtonClicks(self, label):  # noqa: N802
        return self._clicks.pop(0) if self._clicks else 1

    def DeleteButton(self, label):  # noqa: N802
        self.buttons.remove((label, START_BUTTON[1]))


class TestWaitForStart(unittest.TestCase):
    def test_returns_once_start_is_clicked_and_removes_the_button(self):
        meshcat = _Meshcat([0, 0, 1])
        self.assertTrue(wait_for_start(meshcat, poll=0.001))
        self.assertEqual(meshcat.buttons, [])
        self.assertEqual(meshcat._clicks, [])

    def test_times_out_without_a_click(self):
        meshcat = start_meshcat(announce=False)
        self.assertFalse(wait_for_start(meshcat, poll=0.01, timeout=0.05))
        with self.assertRaises(RuntimeError):  # the button is gone again
            meshcat.GetButtonClicks(START_BUTTON[0])
