"""The controller Diagram: sensor signals in, motor command out.

It sees only what the real robot provides (joint encoders, IMU, foot pressure sensors, the
head camera and the operator's command), never the plant's context, so the same Diagram
could be driven by hardware. The one exception is the `ground_truth` estimator for
ablations, which takes the plant state and is named as such in reports. The pipeline reads
top to bottom in `_add_locomotion`, one "add X" step per component.
"""

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from quad_drake.control.controller_config import ControllerConfig
from quad_drake.control.convex_mpc import ConvexMpc
from quad_drake.control.leg_controller import LegController
from quad_drake.control.safe_stand import SafeStandSupervisor
from quad_drake.control.stand_controller import StandController
from quad_drake.control.swing_controller import SwingController
from quad_drake.control.whole_body_controller import WholeBodyController
from quad_drake.estimation.contact_detector import ContactDetector
from quad_drake.estimation.linear_kalman_filter import LinearKalmanFilter, StartOnMap
from quad_drake.estimation.mass_estimator import MassEstimator
from quad_drake.gait.gait_scheduler import GaitScheduler
from quad_drake.planning.body_reference import BodyReference
from quad_drake.planning.footstep_planner import FootstepPlanner
from quad_drake.planning.global_height import GlobalHeightLine
from quad_drake.planning.speed_limit import TerrainSpeedLimit
from quad_drake.terrain.stair_model import StairModel
from quad_drake.terrain.terrain_mapper import TerrainMapper

SENSOR_INPUTS = (
    "joint_positions",
    "joint_velocities",
    "imu_orientation",
    "imu_angular_velocity",
    "imu_acceleration",
    "foot_forces",
    "command",
)
"""The controller Diagram's inputs from the robot and the operator (plus depth_image with
perception; plant_state instead of the IMU with the ground-truth estimator)."""


@dataclasses.dataclass
class _Parts:
    """The locomotion controller's systems, as the builder adds them (None: not used)."""

    contact: object = None
    gait: object = None
    estimator: object = None
    body: object = None
    footsteps: object = None
    mapper: object = None
    stairs: object = None
    terrain_map: object = None  # the map's output port (the mapper's or the stair model's)
    mpc: object = None
    weighing: object = None
    swing: object = None
    legs: object = None
    speed_limit: object = None
    safe_stand: object = None


def make_controller_diagram(
    *,
    robot,
    config: ControllerConfig,
    start: StartOnMap | None = None,
    global_height_line: GlobalHeightLine | None = None,
    ground_truth_estimator=None,
    camera=None,
    solver_failures=None,
):
    """The controller for `config` (resolved: with `baseline`, control/baseline.yaml laid
    over it). start: where the robot starts (the Kalman filter's initial estimate);
    global_height_line: the known obstacle's ground line (with global_height_heuristic);
    ground_truth_estimator: a LeafSystem fed the plant state, instead of the Kalman filter;
    camera: the depth camera's parameters (perception); solver_failures: {"mpc": windows,
    "wbic": windows} of injected solver failures ((start [s], end [s]); a scenario's
    !SolverFailure).

    Inputs (those the mode uses): SENSOR_INPUTS; depth_image with perception; plant_state
    with the ground-truth estimator. Outputs: motor_command ([q_des, v_des, kp, kd,
    tau_ff], 60); locomotion also planned_contact, swing_progress, detected_contact,
    estimated_base_state, mpc_statistics, footholds, planned_footholds, walking_plane,
    reference_trajectory, mpc_foot_forces, predicted_trajectory, foot_references,
    safety_status; with WBIC wbic_statistics; with the weighing mass_scale; with
    perception terrain_map; with the stair model terrain_map and flight.
    """
    config = config.resolved()
    builder = DiagramBuilder()
    if config.mode == "stand":
        _add_stand(builder, robot=robot, config=config)
    else:
        if config.perception and camera is None:
            raise ValueError(
                "controller.perception: needs the depth camera's parameters (sensors.depth_camera)"
            )
        failures = solver_failures or {}
        parts = _Parts()
        _add_contact_and_gait(builder, parts, robot, config)
        _add_estimator(builder, parts, robot, config, start, ground_truth_estimator)
        _add_terrain_map(builder, parts, robot, config, camera)
        _add_body_reference(builder, parts, robot, config, global_height_line)
        _add_footsteps(builder, parts, robot, config)
        _add_mpc(builder, parts, robot, config, failures.get("mpc", ()))
        _add_swing_and_legs(builder, parts, robot, config, failures.get("wbic", ()))
        _add_safe_stand(builder, parts, robot, config)
        _export_inputs(builder, parts, config, ground_truth=ground_truth_estimator is not None)
        _export_outputs(builder, parts, config)
    diagram = builder.Build()
    diagram.set_name("controller")
    return diagram


def _add_stand(builder, *, robot, config):
    stand = builder.AddSystem(
        StandController(robot=robot, params=config.stand, period=config.period)
    )
    builder.ExportInput(stand.joint_positions_input, "joint_positions")
    builder.ExportInput(stand.joint_velocities_input, "joint_velocities")
    builder.ExportOutput(stand.motor_command_output, "motor_command")


def _add_contact_and_gait(builder, parts, robot, config):
    """Which feet touch the ground (foot sensors, paper 3.4), and when each leg should
    (paper 3.5; with early contact, eq. 9, a sensed touchdown starts the stance)."""
    parts.contact = builder.AddSystem(ContactDetector(params=config.contact, period=config.period))
    parts.gait = builder.AddSystem(
        GaitScheduler(
            params=config.schedule_params(),
            early_contact=config.early_contact,
            late_contact=config.early_contact,
        )
    )
    builder.Connect(parts.contact.contact_output, parts.gait.detected_contact_input)


def _add_estimator(builder, parts, robot, config, start, ground_truth_estimator):
    """Where the body is: the Kalman filter over legs and IMU, or ground truth (ablations)."""
    if ground_truth_estimator is not None:
        parts.estimator = builder.AddSystem(ground_truth_estimator)
        return
    parts.estimator = builder.AddSystem(
        LinearKalmanFilter(robot=robot, params=config.kalman, start=start, period=config.period)
    )
    builder.Connect(parts.gait.contact_output, parts.estimator.contact_input)
    builder.Connect(parts.gait.stance_progress_output, parts.estimator.stance_progress_input)


def _add_body_reference(builder, parts, robot, config, global_height_line):
    """Where the body should go: the command integrated over the horizon, with the walking
    plane (eq. 6-8), the heuristics (3.3) or the global height line (Fig. 4)."""
    parts.body = builder.AddSystem(
        BodyReference(
            robot=robot,
            params=config.body,
            horizon_steps=config.mpc.horizon_steps,
            mpc_dt=config.mpc.dt,
            walking_plane=config.walking_plane,
            heuristics=config.heuristics if config.pitch_roll_heuristics else None,
            global_height=global_height_line if config.global_height_heuristic else None,
            period=config.period,
        )
    )
    builder.Connect(parts.estimator.GetOutputPort("base_state"), parts.body.base_state_input)
    builder.Connect(
        parts.estimator.GetOutputPort("foot_positions"), parts.body.foot_positions_input
    )
    builder.Connect(parts.gait.contact_output, parts.body.contact_input)


def _add_footsteps(builder, parts, robot, config):
    """Where the swing feet land (Raibert, eq. 10); with a terrain map (the head camera's,
    or the blind stair model's), moved off the mapped edges (Fig. 7)."""
    connect = builder.Connect
    footsteps = parts.footsteps = builder.AddSystem(
        FootstepPlanner(
            robot=robot,
            params=config.footstep,
            terrain_map=config.maps_terrain,
            period=config.period,
        )
    )
    connect(parts.estimator.GetOutputPort("base_state"), footsteps.base_state_input)
    connect(parts.estimator.GetOutputPort("foot_positions"), footsteps.foot_positions_input)
    connect(parts.gait.contact_output, footsteps.contact_input)
    connect(parts.gait.swing_progress_output, footsteps.swing_progress_input)
    connect(parts.gait.swing_duration_output, footsteps.swing_duration_input)
    connect(parts.gait.stance_duration_output, footsteps.stance_duration_input)
    terrain_map = parts.terrain_map
    if terrain_map is None:
        return
    connect(terrain_map, footsteps.terrain_map_input)
    if config.early_contact and config.schedule.touchdown_on_mapped_ground:
        connect(footsteps.touchdown_gate_output, parts.gait.touchdown_gate_input)
    if config.speed_limit.enabled:
        # Slower where the map shows steps.
        parts.speed_limit = builder.AddSystem(TerrainSpeedLimit(params=config.speed_limit))
        connect(parts.estimator.GetOutputPort("base_state"), parts.speed_limit.base_state_input)
        connect(terrain_map, parts.speed_limit.terrain_map_input)


def _add_terrain_map(builder, parts, robot, config, camera):
    """The terrain map, where the controller has one: the head camera's elevation map, or
    the blind stair model's."""
    if config.perception:
        parts.terrain_map = _add_terrain_mapper(builder, parts, config, camera)
    elif config.stair_model.enabled:
        parts.terrain_map = _add_stair_model(builder, parts, robot, config)


def _add_terrain_mapper(builder, parts, config, camera):
    """The head camera's elevation map (paper 3.6); returns its terrain_map port."""
    mapper = parts.mapper = builder.AddSystem(
        TerrainMapper(camera=camera, params=config.terrain_map)
    )
    builder.Connect(parts.estimator.GetOutputPort("base_state"), mapper.base_state_input)
    builder.Connect(parts.estimator.GetOutputPort("foot_positions"), mapper.foot_positions_input)
    return mapper.terrain_map_output


def _add_stair_model(builder, parts, robot, config):
    """Blind: the flight learnt from the feet, as a terrain map (ours, F8); returns its
    terrain_map port."""
    stairs = parts.stairs = builder.AddSystem(
        StairModel(
            robot=robot,
            params=config.stair_model,
            map_params=config.terrain_map,
            period=config.period,
        )
    )
    builder.Connect(parts.estimator.GetOutputPort("base_state"), stairs.base_state_input)
    builder.Connect(parts.estimator.GetOutputPort("foot_positions"), stairs.foot_positions_input)
    builder.Connect(parts.gait.contact_output, stairs.contact_input)
    builder.Connect(parts.contact.contact_output, stairs.detected_contact_input)
    return stairs.terrain_map_output


def _add_mpc(builder, parts, robot, config, failures):
    """The ground reaction forces over the horizon (convex MPC, eq. 1-4); with the weighing
    (ours), for the mass the robot measured while it stood."""
    connect = builder.Connect
    mpc = parts.mpc = builder.AddSystem(
        ConvexMpc(
            robot=robot,
            params=config.mpc,
            force_limits=config.force_limits,
            period=config.period,
            failures=failures,
        )
    )
    connect(parts.body.mpc_state_output, mpc.base_state_input)
    connect(parts.body.reference_trajectory_output, mpc.reference_trajectory_input)
    # Lever arms: stance feet where they are, swing feet where they will land (the MPC plans
    # their forces after touchdown).
    connect(parts.footsteps.footholds_output, mpc.foot_positions_input)
    connect(parts.gait.contact_table_output, mpc.contact_table_input)
    connect(parts.gait.contact_output, mpc.contact_input)
    if config.mass.enabled:
        parts.weighing = builder.AddSystem(
            MassEstimator(
                robot=robot,
                params=config.mass,
                start_time=config.schedule.start_time,
                period=config.period,
            )
        )
        connect(parts.contact.contact_output, parts.weighing.contact_input)
        connect(parts.weighing.mass_scale_output, mpc.mass_scale_input)


def _add_swing_and_legs(builder, parts, robot, config, wbic_failures):
    """The swing feet's references (lift-off latch, profile, stumble restart, reach-down),
    then the joint commands: whole-body impulse control (eq. 5), or MIT's swing impedance
    and stance -J^T f."""
    connect = builder.Connect
    base_state = parts.estimator.GetOutputPort("base_state")
    swing = parts.swing = builder.AddSystem(
        SwingController(robot=robot, params=config.swing, period=config.period)
    )
    connect(base_state, swing.base_state_input)
    connect(parts.gait.contact_output, swing.contact_input)
    connect(parts.gait.swing_progress_output, swing.swing_progress_input)
    connect(parts.gait.swing_duration_output, swing.swing_duration_input)
    connect(parts.footsteps.footholds_output, swing.footholds_input)
    connect(parts.footsteps.swing_heights_output, swing.swing_heights_input)
    connect(parts.footsteps.swing_lift_fractions_output, swing.swing_lift_fractions_input)
    if config.early_contact and config.schedule.touchdown_only_descending:
        # (A state output: the scheduler sees the last tick's reference, no loop.)
        connect(swing.swing_reference_output, parts.gait.swing_reference_input)
    if config.wbic:
        legs = parts.legs = builder.AddSystem(
            WholeBodyController(
                robot=robot,
                params=config.whole_body,
                force_limits=config.force_limits,
                period=config.period,
                failures=wbic_failures,
            )
        )
        connect(parts.body.desired_state_output, legs.body_reference_input)
        if parts.weighing is not None:
            connect(parts.weighing.mass_scale_output, legs.mass_scale_input)
    else:
        legs = parts.legs = builder.AddSystem(
            LegController(robot=robot, params=config.legs, period=config.period)
        )
    connect(base_state, legs.GetInputPort("base_state"))
    connect(parts.gait.contact_output, legs.GetInputPort("contact"))
    connect(swing.foot_references_output, legs.GetInputPort("foot_references"))
    connect(parts.mpc.foot_forces_output, legs.GetInputPort("foot_forces"))


def _add_safe_stand(builder, parts, robot, config):
    """The watch over the solvers: the legs' command passes through it, and it stands the
    robot when the MPC's or the WBIC's solver has failed too long (ours, F9)."""
    connect = builder.Connect
    safe_stand = parts.safe_stand = builder.AddSystem(
        SafeStandSupervisor(
            robot=robot, params=config.safe_stand, stand=config.stand, period=config.period
        )
    )
    connect(parts.legs.GetOutputPort("motor_command"), safe_stand.locomotion_command_input)
    connect(parts.mpc.statistics_output, safe_stand.mpc_statistics_input)
    if config.wbic:
        connect(parts.legs.statistics_output, safe_stand.wbic_statistics_input)


def _export_inputs(builder, parts, config, *, ground_truth: bool):
    """The robot's signals and the operator's command, each to every system that reads it."""

    def export(name, *ports):
        builder.ExportInput(ports[0], name)
        for port in ports[1:]:
            builder.ConnectInput(name, port)

    joint_readers = [parts.swing, parts.legs] + ([] if ground_truth else [parts.estimator])
    export(
        "joint_positions",
        *[system.GetInputPort("joint_positions") for system in joint_readers],
        parts.safe_stand.joint_positions_input,
    )
    export(
        "joint_velocities", *[system.GetInputPort("joint_velocities") for system in joint_readers]
    )
    accelerometers = []
    if ground_truth:
        export("plant_state", parts.estimator.GetInputPort("plant_state"))
    else:
        export("imu_orientation", parts.estimator.imu_orientation_input)
        export("imu_angular_velocity", parts.estimator.imu_angular_velocity_input)
        accelerometers.append(parts.estimator.imu_acceleration_input)
    if parts.weighing is not None:
        accelerometers.append(parts.weighing.imu_acceleration_input)
    if accelerometers:
        export("imu_acceleration", *accelerometers)
    # The command reaches the body reference and the footstep planner, through the terrain
    # speed limit where there is one.
    command_readers = [parts.body.command_input, parts.footsteps.command_input]
    if parts.speed_limit is not None:
        for port in command_readers:
            builder.Connect(parts.speed_limit.command_output, port)
        command_readers = [parts.speed_limit.command_input]
    export("command", *command_readers)
    export(
        "foot_forces",
        parts.contact.foot_forces_input,
        *([] if parts.weighing is None else [parts.weighing.foot_forces_input]),
    )
    if parts.mapper is not None:
        export("depth_image", parts.mapper.depth_input)


def _export_outputs(builder, parts, config):
    outputs = {
        "motor_command": parts.safe_stand.motor_command_output,
        "safety_status": parts.safe_stand.status_output,
        "planned_contact": parts.gait.contact_output,
        "swing_progress": parts.gait.swing_progress_output,
        "detected_contact": parts.contact.contact_output,
        "estimated_base_state": parts.estimator.GetOutputPort("base_state"),
        "mpc_statistics": parts.mpc.statistics_output,
        "footholds": parts.footsteps.footholds_output,
        "planned_footholds": parts.footsteps.planned_footholds_output,
        "walking_plane": parts.body.walking_plane_output,
        "reference_trajectory": parts.body.reference_trajectory_output,
        "mpc_foot_forces": parts.mpc.foot_forces_output,
        "predicted_trajectory": parts.mpc.predicted_trajectory_output,
        "foot_references": parts.swing.foot_references_output,
    }
    if config.wbic:
        outputs["wbic_statistics"] = parts.legs.statistics_output
    if parts.weighing is not None:
        outputs["mass_scale"] = parts.weighing.mass_scale_output
    if parts.mapper is not None:
        outputs["terrain_map"] = parts.mapper.terrain_map_output
    if parts.stairs is not None:
        outputs["terrain_map"] = parts.stairs.terrain_map_output
        outputs["flight"] = parts.stairs.flight_output
    for name, port in outputs.items():
        builder.ExportOutput(port, name)
