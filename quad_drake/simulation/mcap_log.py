"""A run's logs as an MCAP file that Foxglove opens (`--mcap PATH`), written after the run
from the Diagram's loggers with the foxglove-sdk's schemas (protobuf) and JSON channels.

Channels (log time = simulated time; one message per logged sample unless noted):

- /tf (foxglove.FrameTransforms): world -> every robot body (ground truth), and world ->
  base_estimate (the estimator's pose).
- /robot, /terrain (foxglove.SceneUpdate, once at t = 0): the robot's collision shapes
  locked to their bodies' frames, and the terrain's boxes.
- /joint_states (foxglove.JointStates): position [rad], velocity [rad/s], effort (the
  motor drivers' torque [N m]) of the 12 joints.
- /contacts (JSON): per leg the sensed normal force [N], planned stance and detected contact.
- /mpc/forces (JSON): per leg the MPC's planned ground reaction force [N] (world).
- /mpc/trajectory (foxglove.PosesInFrame): the MPC's predicted COM path over its horizon.
- /footholds (foxglove.SceneUpdate): the planned footholds as spheres; /swing (JSON): each
  foot's swing reference position [m] (world).
- /body_reference (JSON): the MPC's first reference row (MPC_STATE_NAMES); /estimate
  (JSON): estimated and true base position [m] and velocity [m/s].
- metadata "report": every top-level report key, its value as JSON text.
"""

import json
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from quad_drake.robot.model import LEG_NAMES
from quad_drake.simulation.log_columns import JOINTS, MPC_STATE_NAMES

ROBOT_COLOR = (0.85, 0.55, 0.15, 1.0)
TERRAIN_COLOR = (0.6, 0.6, 0.65, 1.0)
FOOTHOLD_RADIUS = 0.02
"""[m] The footholds' spheres."""
FOOTHOLD_COLOR = (0.1, 0.6, 0.9, 1.0)


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


def _stamp(messages, seconds: float):
    nanoseconds = _ns(seconds)
    return messages.Timestamp(sec=nanoseconds // 10**9, nsec=nanoseconds % 10**9)


def _vector_and_quaternion(messages, X: RigidTransform):
    p = X.translation()
    w, x, y, z = X.rotation().ToQuaternion().wxyz()
    return messages.Vector3(x=p[0], y=p[1], z=p[2]), messages.Quaternion(x=x, y=y, z=z, w=w)


def _pose(messages, X: RigidTransform):
    position, orientation = _vector_and_quaternion(messages, X)
    return messages.Pose(position=position, orientation=orientation)


def _position_pose(messages, p):
    """A Pose at point p [m] (world) with no rotation."""
    return messages.Pose(
        position=messages.Vector3(x=p[0], y=p[1], z=p[2]),
        orientation=messages.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
    )


def _frame_transform(messages, time: float, child: str, X_WC: RigidTransform):
    """The FrameTransform world -> child at time [s]."""
    translation, rotation = _vector_and_quaternion(messages, X_WC)
    return messages.FrameTransform(
        timestamp=_stamp(messages, time),
        parent_frame_id="world",
        child_frame_id=child,
        translation=translation,
        rotation=rotation,
    )


def _color(messages, rgba):
    return messages.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _shape_primitives(messages, shape, X_BG: RigidTransform, rgba) -> dict:
    """SceneEntity keyword lists (cubes, spheres, cylinders) for one Drake shape."""
    pose, color = _pose(messages, X_BG), _color(messages, rgba)
    if isinstance(shape, Box):
        size = messages.Vector3(x=shape.width(), y=shape.depth(), z=shape.height())
        return {"cubes": [messages.CubePrimitive(pose=pose, size=size, color=color)]}
    if isinstance(shape, Sphere):
        d = 2 * shape.radius()
        size = messages.Vector3(x=d, y=d, z=d)
        return {"spheres": [messages.SpherePrimitive(pose=pose, size=size, color=color)]}
    if isinstance(shape, Cylinder | Capsule):
        d = 2 * shape.radius()
        size = messages.Vector3(x=d, y=d, z=shape.length())
        return {
            "cylinders": [
                messages.CylinderPrimitive(
                    pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color
                )
            ]
        }
    return {}


def _robot_scene(messages, sim):
    """The robot's collision shapes, one entity per body, locked to the body's frame."""
    inspector = sim.scene_graph.model_inspector()
    entities = []
    for index in sim.plant.GetBodyIndices(sim.model_instance):
        body = sim.plant.get_body(index)
        primitives = {"cubes": [], "spheres": [], "cylinders": []}
        for geometry in sim.plant.GetCollisionGeometriesForBody(body):
            shapes = _shape_primitives(
                messages,
                inspector.GetShape(geometry),
                inspector.GetPoseInFrame(geometry),
                ROBOT_COLOR,
            )
            for key, items in shapes.items():
                primitives[key] += items
        if any(primitives.values()):
            entities.append(
                messages.SceneEntity(
                    timestamp=messages.Timestamp(sec=0, nsec=0),
                    frame_id=body.name(),
                    id=f"robot/{body.name()}",
                    frame_locked=True,
                    **primitives,
                )
            )
    return messages.SceneUpdate(entities=entities)


def _terrain_scene(messages, terrain):
    cubes = []
    for block in terrain.blocks():
        X_WG = RigidTransform(
            RotationMatrix.MakeZRotation(block.yaw) @ RotationMatrix.MakeYRotation(block.pitch),
            np.asarray(block.center, dtype=float),
        )
        size = messages.Vector3(x=block.size[0], y=block.size[1], z=block.size[2])
        cubes.append(
            messages.CubePrimitive(
                pose=_pose(messages, X_WG), size=size, color=_color(messages, TERRAIN_COLOR)
            )
        )
    return messages.SceneUpdate(
        entities=[
            messages.SceneEntity(
                timestamp=messages.Timestamp(sec=0, nsec=0),
                frame_id="world",
                id="terrain",
                cubes=cubes,
            )
        ]
    )


def _body_transforms(messages, sim, q_row, context, time: float):
    sim.plant.SetPositions(context, q_row)
    bodies = [sim.plant.get_body(index) for index in sim.plant.GetBodyIndices(sim.model_instance)]
    return [
        _frame_transform(messages, time, body.name(), sim.plant.EvalBodyPoseInWorld(context, body))
        for body in bodies
    ]


def _legs(values, width: int) -> dict:
    rows = np.asarray(values, dtype=float).reshape(len(LEG_NAMES), width)
    return {
        leg: (row.tolist() if width > 1 else float(row[0])) for leg, row in zip(LEG_NAMES, rows)
    }


def write_mcap(path: Path, *, sim, logs: dict, report: dict, log_columns: dict):
    """Writes the run's MCAP file at path (replacing one there). logs: {name: Drake
    VectorLog}; log_columns: simulation/log_columns.signal_columns."""
    import foxglove
    from foxglove import messages
    from foxglove.channels import (
        FrameTransformsChannel,
        JointStatesChannel,
        PosesInFrameChannel,
        SceneUpdateChannel,
    )

    path.parent.mkdir(parents=True, exist_ok=True)
    context = foxglove.Context()
    writer = foxglove.open_mcap(path, allow_overwrite=True, context=context)
    try:
        tf = FrameTransformsChannel("/tf", context=context)
        robot = SceneUpdateChannel("/robot", context=context)
        terrain = SceneUpdateChannel("/terrain", context=context)
        robot.log(_robot_scene(messages, sim), log_time=0)
        terrain.log(_terrain_scene(messages, sim.terrain), log_time=0)
        _write_state(messages, sim, logs, tf, JointStatesChannel("/joint_states", context=context))
        if "estimated_base_state" in logs:
            _write_controller(
                foxglove,
                messages,
                logs,
                context,
                tf,
                PosesInFrameChannel("/mpc/trajectory", context=context),
                SceneUpdateChannel("/footholds", context=context),
            )
        contacts = foxglove.Channel("/contacts", context=context)
        times, forces = logs["foot_forces"].sample_times(), logs["foot_forces"].data().T
        planned = logs.get("planned_contact")
        detected = logs.get("detected_contact")
        for k, time in enumerate(times):
            message = {"sensed_force_N": _legs(forces[k], 1)}
            if planned is not None:
                message["planned_stance"] = _legs(planned.data()[:, k], 1)
                message["detected_contact"] = _legs(detected.data()[:, k], 1)
            contacts.log(message, log_time=_ns(time))
        writer.write_metadata("report", {key: json.dumps(value) for key, value in report.items()})
        writer.write_metadata(
            "columns", {name: json.dumps(columns) for name, columns in log_columns.items()}
        )
    finally:
        writer.close()


def _write_state(messages, sim, logs, tf, joint_states):
    times, states = logs["state"].sample_times(), logs["state"].data().T
    maps = sim.index_maps
    torque_times, torques = logs["actuation"].sample_times(), logs["actuation"].data().T
    project_torques = np.empty_like(torques)
    project_torques[:, maps.actuator_from_project] = torques
    plant_context = sim.plant.CreateDefaultContext()
    for k, time in enumerate(times):
        q, v = states[k, : maps.nq], states[k, maps.nq :]
        tf.log(
            messages.FrameTransforms(
                transforms=_body_transforms(messages, sim, q, plant_context, time)
            ),
            log_time=_ns(time),
        )
        effort = project_torques[min(k, len(torque_times) - 1)]
        joint_states.log(
            messages.JointStates(
                timestamp=_stamp(messages, time),
                joints=[
                    messages.JointState(
                        name=name,
                        position=float(q[maps.drake_q_joints[j]]),
                        velocity=float(v[maps.drake_v_joints[j]]),
                        effort=float(effort[j]),
                    )
                    for j, name in enumerate(JOINTS)
                ],
            ),
            log_time=_ns(time),
        )


def _write_controller(foxglove, messages, logs, context, tf, trajectory, footholds):
    """The estimate, the MPC's plan, the footholds, the swing and the body reference."""
    estimate_channel = foxglove.Channel("/estimate", context=context)
    forces_channel = foxglove.Channel("/mpc/forces", context=context)
    swing_channel = foxglove.Channel("/swing", context=context)
    reference_channel = foxglove.Channel("/body_reference", context=context)
    diameter = 2 * FOOTHOLD_RADIUS
    times = logs["estimated_base_state"].sample_times()
    estimate = logs["estimated_base_state"].data().T
    data = {
        name: logs[name].data().T
        for name in (
            "mpc_foot_forces",
            "predicted_trajectory",
            "footholds",
            "foot_references",
            "reference_trajectory",
        )
    }
    for k, time in enumerate(times):
        stamp = _ns(time)
        wxyz, p = estimate[k, 0:4], estimate[k, 4:7]
        X_WB = RigidTransform(Quaternion(wxyz / np.linalg.norm(wxyz)), p)
        tf.log(
            messages.FrameTransforms(
                transforms=[_frame_transform(messages, time, "base_estimate", X_WB)]
            ),
            log_time=stamp,
        )
        estimate_channel.log(
            {"position_m": p.tolist(), "velocity_mps": estimate[k, 10:13].tolist()}, log_time=stamp
        )
        forces_channel.log(_legs(data["mpc_foot_forces"][k], 3), log_time=stamp)
        predicted = data["predicted_trajectory"][k].reshape(-1, len(MPC_STATE_NAMES))
        trajectory.log(
            messages.PosesInFrame(
                timestamp=_stamp(messages, time),
                frame_id="world",
                poses=[_position_pose(messages, row[3:6]) for row in predicted],
            ),
            log_time=stamp,
        )
        footholds.log(
            messages.SceneUpdate(
                entities=[
                    messages.SceneEntity(
                        timestamp=_stamp(messages, time),
                        frame_id="world",
                        id="footholds",
                        spheres=[
                            messages.SpherePrimitive(
                                pose=_position_pose(messages, f),
                                size=messages.Vector3(x=diameter, y=diameter, z=diameter),
                                color=_color(messages, FOOTHOLD_COLOR),
                            )
                            for f in data["footholds"][k].reshape(4, 3)
                        ],
                    )
                ]
            ),
            log_time=stamp,
        )
        swing_channel.log(_legs(data["foot_references"][k][:12], 3), log_time=stamp)
        reference = data["reference_trajectory"][k][: len(MPC_STATE_NAMES)]
        reference_channel.log(
            dict(zip(MPC_STATE_NAMES, reference.tolist(), strict=True)), log_time=stamp
        )
