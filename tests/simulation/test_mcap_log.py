"""The MCAP log (simulation/mcap_log.py) reads back with the mcap reader: every channel is
there, one message per logged sample, and its values are the run's; the .npz logs carry
their column names."""

import json
import tempfile
import unittest
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from quad_drake.robot.model import LEG_NAMES
from quad_drake.scenario import load_scenario
from quad_drake.simulation.log_columns import JOINTS
from quad_drake.simulation.runner import RunOptions, run_scenario

TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/robot": "foxglove.SceneUpdate",
    "/terrain": "foxglove.SceneUpdate",
    "/joint_states": "foxglove.JointStates",
    "/contacts": None,
    "/mpc/forces": None,
    "/mpc/trajectory": "foxglove.PosesInFrame",
    "/footholds": "foxglove.SceneUpdate",
    "/swing": None,
    "/body_reference": None,
    "/estimate": None,
}


class _JsonDecoders:
    """The mcap reader's decoder factory for the JSON channels."""

    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


@pytest.mark.slow
class TestMcapLog(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        from mcap.reader import make_reader
        from mcap_protobuf.decoder import DecoderFactory

        cls.folder = tempfile.TemporaryDirectory()
        folder = Path(cls.folder.name)
        scenario = load_scenario(scenario_name="trot_flat")
        cls.report = run_scenario(
            scenario,
            "trot_flat",
            RunOptions(duration=1.6, mcap_path=folder / "run.mcap", logs_path=folder / "run.npz"),
        )
        cls.logs = dict(np.load(folder / "run.npz"))
        cls.messages = {}
        with open(folder / "run.mcap", "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory(), _JsonDecoders()])
            cls.schemas = {}
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                cls.schemas[channel.topic] = schema.name
                cls.messages.setdefault(channel.topic, []).append((message.log_time, decoded))
            cls.metadata = {record.name: record.metadata for record in reader.iter_metadata()}

    @classmethod
    def tearDownClass(cls):
        cls.folder.cleanup()

    def test_every_channel_with_one_message_per_sample(self):
        samples = len(self.logs["state_t"])
        for topic, schema in TOPICS.items():
            with self.subTest(topic=topic):
                self.assertIn(topic, self.messages)
                if schema is not None:
                    self.assertEqual(self.schemas[topic], schema)
                expected = {"/robot": 1, "/terrain": 1, "/tf": 2 * samples}.get(topic, samples)
                self.assertEqual(len(self.messages[topic]), expected)

    def test_joint_states_and_poses_are_the_plants(self):
        states, columns = self.logs["state"], list(self.logs["state_columns"])
        k = len(states) // 2
        time_ns, joint_states = self.messages["/joint_states"][k]
        self.assertEqual(time_ns, round(self.logs["state_t"][k] * 1e9))
        for joint in joint_states.joints:
            with self.subTest(joint=joint.name):
                self.assertIn(joint.name, JOINTS)
                self.assertAlmostEqual(
                    joint.position, states[k, columns.index(f"{joint.name}_joint_q")], places=9
                )
                self.assertAlmostEqual(
                    joint.velocity, states[k, columns.index(f"{joint.name}_joint_w")], places=9
                )
        truth = [m for t, m in self.messages["/tf"] if t == time_ns]
        trunk = [f.translation for m in truth for f in m.transforms if f.child_frame_id == "trunk"][
            0
        ]
        base = [columns.index(f"base_{axis}") for axis in "xyz"]
        assert_allclose([trunk.x, trunk.y, trunk.z], states[k, base], atol=1e-9)

    def test_controller_channels_are_the_logged_signals(self):
        k = len(self.logs["state_t"]) // 2
        _, forces = self.messages["/mpc/forces"][k]
        logged = self.logs["mpc_foot_forces"][k].reshape(4, 3)
        for leg, row in zip(LEG_NAMES, logged):
            assert_allclose(forces[leg], row, atol=1e-9)
        _, contacts = self.messages["/contacts"][k]
        assert_allclose(
            [contacts["sensed_force_N"][leg] for leg in LEG_NAMES], self.logs["foot_forces"][k]
        )
        _, trajectory = self.messages["/mpc/trajectory"][k]
        self.assertEqual(len(trajectory.poses), self.logs["predicted_trajectory"].shape[1] // 12)

    def test_report_metadata_and_npz_columns(self):
        report = {key: json.loads(value) for key, value in self.metadata["report"].items()}
        self.assertEqual(report["success"], self.report["success"])
        self.assertEqual(report["sim_time_s"], self.report["sim_time_s"])
        for name in ("state", "actuation", "footholds", "reference_trajectory"):
            with self.subTest(name=name):
                self.assertEqual(len(self.logs[f"{name}_columns"]), self.logs[name].shape[1])
        self.assertEqual(list(self.logs["footholds_columns"][:3]), ["FR_x", "FR_y", "FR_z"])
