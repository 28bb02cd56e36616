"""Meshcat: the live page is served, a real browser draws the robot, the replay is small.

The browser test runs headless Chromium with SwiftShader (software WebGL), so it needs
no GPU or display. It compares a screenshot of the scene with the robot against one of
the same scene after the robot's geometry is deleted: if WebGL or the robot's publication
fails, the two are the same and the test fails.
"""

import base64
import os
import re
import shutil
import signal
import subprocess
import tempfile
import unittest
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from quad_drake.scenario import load_scenario
from quad_drake.simulation.diagram_builder import make_diagram
from quad_drake.simulation.runner import RunOptions, prepare_simulator, run_scenario
from quad_drake.visualization.meshcat_server import start_meshcat

CHROMIUM = "/usr/bin/chromium"
WINDOW = (800, 600)  # width, height [px]

# WebGL without a GPU is SwiftShader (software). "--use-angle=swiftshader" with
# "--enable-unsafe-swiftshader" asks for it explicitly (newer Chromium no longer falls back
# to it silently); "--use-gl=swiftshader" without "--enable-unsafe-swiftshader" leaves
# WebGL unavailable (a blank page), which the uniform-screenshot check below reports.
CHROMIUM_FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    f"--window-size={WINDOW[0]},{WINDOW[1]}",
    "--virtual-time-budget=5000",
]
CHROMIUM_TIMEOUT_S = 45


def _simulated_stand(duration):
    """A Meshcat showing the "stand" scenario after `duration` seconds of simulation."""
    meshcat = start_meshcat(announce=False)
    scenario = load_scenario(scenario_name="stand")
    sim = make_diagram(scenario, meshcat=meshcat)
    simulator = prepare_simulator(scenario, sim)
    simulator.AdvanceTo(duration)
    return meshcat, sim, simulator


def _screenshot(url, png_path, user_data_dir):
    """Headless Chromium's screenshot of url, as an (H, W, 3) int array."""
    command = [
        CHROMIUM,
        *CHROMIUM_FLAGS,
        f"--user-data-dir={user_data_dir}",
        f"--screenshot={png_path}",
        url,
    ]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        _, stderr = process.communicate(timeout=CHROMIUM_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # Chromium and its helpers (own group).
        process.communicate()
        raise AssertionError(f"chromium did not finish within {CHROMIUM_TIMEOUT_S} s") from None
    if process.returncode != 0 or not Path(png_path).exists():
        raise AssertionError(f"chromium failed (exit {process.returncode}):\n{stderr[-3000:]}")
    from PIL import Image

    with Image.open(png_path) as image:
        return np.asarray(image.convert("RGB")).astype(int)


class TestMeshcatServesPage(unittest.TestCase):
    @pytest.mark.slow
    def test_page_served_over_http(self):
        meshcat, _, simulator = _simulated_stand(0.3)
        self.assertGreaterEqual(simulator.get_context().get_time(), 0.3)
        url = meshcat.web_url()
        self.assertRegex(url, r"^http://(localhost|127\.0\.0\.1):\d+")
        with urllib.request.urlopen(url, timeout=10) as response:
            self.assertEqual(response.status, 200)
            body = response.read().decode("utf-8", errors="replace")
        self.assertTrue(
            "meshcat" in body.lower() or "<script" in body.lower(),
            f"not a Meshcat page: {body[:300]!r}",
        )


@unittest.skipUnless(shutil.which(CHROMIUM), f"{CHROMIUM} is not installed")
class TestBrowserDrawsRobot(unittest.TestCase):
    @pytest.mark.slow
    def test_robot_drawn_in_headless_chromium(self):
        meshcat, sim, _ = _simulated_stand(0.5)
        robot_path = "/drake/visualizer/" + sim.plant.GetModelInstanceName(sim.model_instance)
        self.assertTrue(meshcat.HasPath(robot_path), robot_path)
        # Look at the robot (standing over the origin) from about 1 m away.
        meshcat.SetCameraPose(
            camera_in_world=np.array([0.8, -0.8, 0.5]), target_in_world=np.array([0.0, 0.0, 0.15])
        )

        with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as tmp:
            tmp = Path(tmp)
            with_robot = _screenshot(meshcat.web_url(), tmp / "with_robot.png", tmp / "profile_1")
            meshcat.Delete(robot_path)
            self.assertFalse(meshcat.HasPath(robot_path))
            without_robot = _screenshot(
                meshcat.web_url(), tmp / "without_robot.png", tmp / "profile_2"
            )

        self.assertEqual(with_robot.shape, (WINDOW[1], WINDOW[0], 3))
        self.assertEqual(without_robot.shape, with_robot.shape)
        # WebGL drew a scene at all (a failed WebGL context leaves a uniform page).
        self.assertGreater(
            np.ptp(with_robot.reshape(-1, 3), axis=0).max(),
            50,
            "the screenshot is uniform: WebGL did not render",
        )

        height, width = with_robot.shape[:2]
        central = (slice(height // 6, 5 * height // 6), slice(width // 6, 5 * width // 6))
        changed = np.abs(with_robot - without_robot).max(axis=2) > 30
        fraction = changed[central].mean()
        # The robot covers about 3 % of the central region from this camera.
        self.assertGreater(
            fraction,
            0.005,
            f"only {fraction:.3%} of the central pixels change when the robot "
            "is deleted: the robot is not drawn",
        )
        # And the change is the robot, in the middle, not something at the page's edges.
        self.assertGreater(changed[central].sum(), 0.8 * changed.sum())


class TestHtmlReplay(unittest.TestCase):
    @pytest.mark.slow
    def test_replay_is_self_contained_and_small(self):
        meshcat = start_meshcat(announce=False)
        scenario = load_scenario(scenario_name="stand")
        with tempfile.TemporaryDirectory() as tmp:
            html_path = Path(tmp) / "replay" / "stand.html"
            report = run_scenario(
                scenario, "stand", RunOptions(duration=2.0, meshcat=meshcat, html_path=html_path)
            )
            self.assertIsInstance(report, dict)
            self.assertTrue(html_path.is_file())
            size = html_path.stat().st_size
            self.assertLess(size, 10 * 1024 * 1024, f"replay is {size / 2**20:.1f} MB")
            html = html_path.read_text(encoding="utf-8")
            self.assertTrue(html_path.with_name("stand.scenario.yaml").is_file())
        self.assertTrue(
            html.lstrip()[:20].lower().startswith(("<!doctype html", "<html")), repr(html[:100])
        )
        # Self-contained: every script is inline (the live page loads its script from
        # the server; the replay must not).
        scripts = re.findall(r"<script\b[^>]*>", html, flags=re.IGNORECASE)
        self.assertTrue(scripts, "no <script> in the replay")
        self.assertEqual([tag for tag in scripts if re.search(r"\bsrc\s*=", tag)], [])
        # The scene and the recording are embedded as base64 msgpack commands: the robot's
        # geometry (set_object under its path) and the animation of its transforms.
        blobs = re.findall(
            r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)', html
        )
        self.assertTrue(blobs, "no embedded scene commands in the replay")
        commands = b"".join(base64.b64decode(blob) for blob in blobs)
        self.assertIn(b"set_object", commands)
        self.assertIn(b"/drake/visualizer/a1/", commands)
        self.assertEqual(commands.count(b"set_animation"), 1)


if __name__ == "__main__":
    unittest.main()
