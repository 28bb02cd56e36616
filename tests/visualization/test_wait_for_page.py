"""The teleop app waits for the page: wait_for_page returns once a browser is connected,
or False at its timeout."""

import unittest

from quad_drake.visualization.meshcat_server import start_meshcat, wait_for_page


class _Meshcat:
    def __init__(self, active):
        self._active = list(active)
        self.polls = 0

    def GetNumActiveConnections(self):  # noqa: N802 - Drake's name
        self.polls += 1
        return self._active.pop(0) if self._active else 1


class TestWaitForPage(unittest.TestCase):
    def test_returns_once_a_page_is_connected(self):
        meshcat = _Meshcat([0, 0, 1])
        self.assertTrue(wait_for_page(meshcat, poll=0.001))
        self.assertEqual(meshcat.polls, 3)

    def test_times_out_without_a_page(self):
        meshcat = start_meshcat(announce=False)
        self.assertFalse(wait_for_page(meshcat, poll=0.01, timeout=0.05))
