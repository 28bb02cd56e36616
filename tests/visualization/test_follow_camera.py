"""The follow camera (visualization/follow_camera.py): it looks at a point ahead of the base
along its heading, from its offset, on the live page and in the replay's recording; the
replay's HTML gets the script that follows the recorded point."""

import math
import tempfile
import unittest
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw

from quad_drake.scenario import load_scenario
from quad_drake.simulation.runner import RunOptions, run_scenario
from quad_drake.visualization.follow_camera import (
    REPLAY_SCRIPT,
    TARGET_PATH,
    FollowCamera,
    FollowCameraParams,
    camera_target,
    follow_in_replay,
)
from quad_drake.visualization.meshcat_server import start_meshcat
from tests.a1_plant import a1_plant


def _trot_replay(meshcat, duration, scenario_text=""):
    """The HTML replay of trot_flat (with scenario_text) run for duration [s]."""
    scenario = load_scenario(scenario_name="trot_flat", scenario_text=scenario_text)
    with tempfile.TemporaryDirectory() as tmp:
        html_path = Path(tmp) / "trot.html"
        run_scenario(
            scenario,
            "trot_flat",
            RunOptions(duration=duration, meshcat=meshcat, html_path=html_path),
        )
        return html_path.read_text(encoding="utf-8")


class _Recording:
    def __init__(self):
        self.transforms = []

    def frame(self, time):
        return round(time * 32)

    def SetTransform(self, frame, path, X):  # noqa: N802 - Drake's name
        self.transforms.append((frame, path, X.translation().copy()))


class _Meshcat:
    """What FollowCamera calls on Meshcat, recorded."""

    def __init__(self):
        self.poses = []
        self.recording = _Recording()

    def SetCameraPose(self, camera_in_world, target_in_world):  # noqa: N802
        self.poses.append((np.array(camera_in_world), np.array(target_in_world)))

    def get_mutable_recording(self):
        return self.recording


class TestFollowCamera(unittest.TestCase):
    def test_target_is_ahead_along_the_heading(self):
        assert_allclose(camera_target([1.0, 2.0, 0.3], math.pi / 2, 0.4), [1.0, 2.4, 0.3])

    def test_live_pose_and_recorded_target(self):
        fixture = a1_plant()
        meshcat = _Meshcat()
        params = FollowCameraParams()
        dut = FollowCamera(meshcat=meshcat, index_maps=fixture.maps, params=params, period=1.0 / 32)
        context = dut.CreateDefaultContext()
        yaw = 0.3
        X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, yaw), [1.5, -0.2, 0.28])
        plant, plant_context = fixture.plant, fixture.plant_context
        body = plant.GetBodyByName(fixture.robot.floating_body_name)
        plant.SetFreeBodyPose(plant_context, body, X_WB)
        dut.plant_state_input.FixValue(context, plant.GetPositionsAndVelocities(plant_context))
        context.SetTime(2.0)
        dut.ForcedPublish(context)
        expected = camera_target(X_WB.translation(), yaw, params.lead)
        ((camera, target),) = meshcat.poses
        assert_allclose(target, expected, atol=1e-12)
        assert_allclose(camera, expected + params.offset, atol=1e-12)
        ((frame, path, recorded),) = meshcat.recording.transforms
        self.assertEqual((frame, path), (64, TARGET_PATH))
        assert_allclose(recorded, expected, atol=1e-12)

    def test_bad_offset_names_its_key(self):
        with self.assertRaises(ValueError) as raised:
            FollowCameraParams(offset=[0.0, 0.0]).validate()
        self.assertIn("visualization.follow_camera.offset", str(raised.exception))


class TestReplay(unittest.TestCase):
    def test_script_follows_the_recorded_node(self):
        html = follow_in_replay("<html></html>")
        self.assertTrue(html.startswith("<html></html>"))
        self.assertIn('viewer.scene_tree.find(["follow_camera_target"])', html)
        self.assertIn("<script>", html)
        self.assertNotIn("TARGET", REPLAY_SCRIPT.replace("TARGET", ""))  # placeholder only

    @pytest.mark.slow
    def test_replay_records_the_target_and_carries_the_script(self):
        import base64
        import re

        meshcat = start_meshcat(announce=False)
        html = _trot_replay(meshcat, 2.0)
        blobs = re.findall(
            r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)', html
        )
        animation = [base64.b64decode(b) for b in blobs if b"set_animation" in base64.b64decode(b)]
        self.assertEqual(len(animation), 1)
        self.assertIn(TARGET_PATH.encode(), animation[0])
        self.assertIn('find(["follow_camera_target"])', html)
        # Turned off: no camera node, no script.
        html = _trot_replay(
            meshcat, 0.5, scenario_text="visualization: {follow_camera: {enabled: false}}"
        )
        self.assertNotIn("follow_camera_target", html)
