"""A Meshcat camera that follows the robot (the live page and the HTML replay).

The point the camera looks at is `lead` ahead of the base along its heading, at the base's
height; the camera sits at `offset` from it. On the live page `FollowCamera` places the
camera and its orbit target there every publish period. For the replay it records that
point's motion into Meshcat's animation as the transform of an empty scene node,
TARGET_PATH (not sent to the live page), and `follow_in_replay` adds to the replay's HTML a
script that moves the camera and its orbit target with that node every frame: the first
frame frames the robot, and the mouse still orbits and zooms around it while it plays.
"""

import dataclasses

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import LeafSystem

TARGET_PATH = "/follow_camera_target"
"""The empty scene node whose recorded transform is the point the replay's camera follows."""

REPLAY_SCRIPT = """
<script>
// quad_drake: the camera follows the scene node TARGET (visualization/follow_camera.py),
// keeping whatever offset from it the viewer's camera has (so the mouse still orbits and
// zooms).
(function () {
  const THREE = MeshCat.THREE;
  function follow() {
    const target = new THREE.Vector3();
    viewer.scene_tree.find(["TARGET"]).object.getWorldPosition(target);
    if (!target.equals(viewer.controls.target)) {
      const offset = viewer.camera.position.clone().sub(viewer.controls.target);
      viewer.controls.target.copy(target);
      viewer.camera.position.copy(target).add(offset);
      viewer.set_dirty();
    }
    requestAnimationFrame(follow);
  }
  requestAnimationFrame(follow);
})();
</script>
"""
"""Appended to a replay's HTML (`viewer` and `MeshCat` are the page's globals)."""


@dataclasses.dataclass
class FollowCameraParams:
    """(YAML key visualization.follow_camera) enabled: the camera follows the robot;
    offset [m]: the camera from the point it looks at, world axes (x ahead, z up);
    lead [m]: that point's distance ahead of the base along its heading."""

    enabled: bool = True
    offset: list[float] = dataclasses.field(default_factory=lambda: [-0.9, -1.5, 0.8])
    lead: float = 0.4

    def validate(self):
        if len(self.offset) != 3:
            raise ValueError("visualization.follow_camera.offset: needs 3 numbers [x, y, z]")
        if not np.linalg.norm(self.offset) > 0.1:
            raise ValueError("visualization.follow_camera.offset: at least 0.1 m from the target")


def camera_target(p_WB, yaw: float, lead: float) -> np.ndarray:
    """The point the camera looks at [m]: lead ahead of the base along its heading."""
    return np.asarray(p_WB, dtype=float) + lead * np.array([np.cos(yaw), np.sin(yaw), 0.0])


class FollowCamera(LeafSystem):
    """Moves Meshcat's camera with the robot (module docstring).

    .. pydrake_system::

        name: follow_camera
        input_ports:
        - plant_state

    plant_state: the plant's [q, v] (the base pose from index_maps). Publishes every
    period [s], at initialization and when forced.
    """

    def __init__(self, *, meshcat, index_maps, params: FollowCameraParams, period: float):
        super().__init__()
        params.validate()
        self.set_name("follow_camera")
        self._meshcat = meshcat
        self._index_maps = index_maps
        self._lead = params.lead
        self._offset = np.asarray(params.offset, dtype=float)
        self.plant_state_input = self.DeclareVectorInputPort(
            "plant_state", index_maps.nq + index_maps.nv
        )
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareInitializationPublishEvent(self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    def target(self, context) -> np.ndarray:
        """The point [m] the camera looks at now (world)."""
        q = self.plant_state_input.Eval(context)[: self._index_maps.nq]
        quaternion_wxyz, p_WB = self._index_maps.base_pose(q)
        R_WB = RotationMatrix(Quaternion(quaternion_wxyz / np.linalg.norm(quaternion_wxyz)))
        return camera_target(p_WB, RollPitchYaw(R_WB).yaw_angle(), self._lead)

    def _publish(self, context):
        target = self.target(context)
        self._meshcat.SetCameraPose(target + self._offset, target)
        recording = self._meshcat.get_mutable_recording()
        recording.SetTransform(
            recording.frame(context.get_time()), TARGET_PATH, RigidTransform(target)
        )

    def frame_for_replay(self, first_target):
        """Puts the camera at the replay's first frame (looking at first_target [m]), the
        pose the replay's HTML starts from; call before Meshcat's StaticHtml."""
        first_target = np.asarray(first_target, dtype=float)
        self._meshcat.SetCameraPose(first_target + self._offset, first_target)


def follow_in_replay(html: str) -> str:
    """html with REPLAY_SCRIPT appended (module docstring)."""
    return html + REPLAY_SCRIPT.replace("TARGET", TARGET_PATH.strip("/"))
