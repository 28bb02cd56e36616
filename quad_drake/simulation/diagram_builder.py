"""The composition root: the one Diagram a Scenario describes.

`make_diagram` builds the Diagram (plant, sensors, command, controller, motor drivers, fall
monitor, loggers, visualisation) that simulation, analysis and export all use, as a list
of "add X" steps each delegated to a small function, as Drake's
examples/hardware_sim/hardware_sim.py does. The parts are the components' (quad_drake.robot,
terrain, sensors, control, estimation, planning, monitoring); the configuration is
quad_drake.scenario's. docs/architecture.md ("The Diagram") draws the result.
"""

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from quad_drake import MODELS_DIR
from quad_drake.common.config_loading import ConfigError, load_typed
from quad_drake.control.controller_config import ControllerConfig
from quad_drake.control.controller_diagram import make_controller_diagram
from quad_drake.control.motor_drivers import MotorDrivers
from quad_drake.estimation.ground_truth import GroundTruthEstimator
from quad_drake.estimation.linear_kalman_filter import StartOnMap
from quad_drake.monitoring.fall_monitor import FallMonitor
from quad_drake.planning.commands import ScriptedCommandSource, Teleop
from quad_drake.planning.global_height import fit_global_height_line
from quad_drake.planning.pitch_roll_heuristics import PitchRollHeuristics
from quad_drake.planning.teleop_command import TeleopCommandSource
from quad_drake.robot.drake_plant import add_robot_to_plant
from quad_drake.robot.index_maps import IndexMaps
from quad_drake.robot.initial_state import initial_configuration
from quad_drake.robot.model import Robot
from quad_drake.scenario import Scenario
from quad_drake.sensors.depth_camera import add_depth_camera
from quad_drake.sensors.foot_force import add_foot_force_sensors
from quad_drake.sensors.imu import add_imu
from quad_drake.sensors.joint_encoders import JointEncoders
from quad_drake.simulation.disturbances import (
    SOLVER_COMPONENTS,
    Push,
    PushSource,
    add_payloads,
    foot_dropouts,
    imu_dropouts,
    sensor_bias,
    solver_failures,
    torque_fractions,
)
from quad_drake.terrain.terrains import Stairs
from quad_drake.visualization.follow_camera import FollowCamera
from quad_drake.visualization.terrain_map_visualizer import TerrainMapVisualizer


@dataclasses.dataclass
class SimulationDiagram:
    """The built Diagram and handles into it."""

    diagram: object
    plant: object
    scene_graph: object
    model_instance: object
    robot: Robot
    index_maps: IndexMaps
    terrain: object
    state_logger: object
    fall_monitor: FallMonitor
    controller: object
    visualizer: object | None = None
    follow_camera: object | None = None
    loggers: dict[str, object] = dataclasses.field(default_factory=dict)
    """Signal logs for the report: command, reference (first MPC row), estimate, mpc."""


@dataclasses.dataclass
class _Plant:
    """The finalised plant and what the other steps need of it."""

    plant: object
    scene_graph: object
    model_instance: object
    robot: Robot
    index_maps: IndexMaps


def make_diagram(
    scenario: Scenario, *, meshcat: Meshcat | None = None, log_period: float = 0.01
) -> SimulationDiagram:
    """Builds the scenario's Diagram. The steps add their systems in this order, which is
    also the order Diagram.SetRandomContext draws the sensors' noise in."""
    builder = DiagramBuilder()
    # Add the plant: the robot on the terrain.
    plant = _add_plant(builder, scenario)
    # Add the pushes of the scenario's disturbances (the payloads are in the plant).
    _add_pushes(builder, scenario, plant)
    # Add the sensors the controller reads (encoders, IMU, foot forces); `sources` names
    # each output port after the controller input it feeds.
    sources = _add_sensors(builder, scenario, plant)
    # Add the operator's command: scripted, or teleoperated from Meshcat.
    sources["command"] = _add_command_source(builder, scenario, meshcat)
    # Add the controller, with its configuration resolved.
    controller_config = _resolved_controller(scenario)
    controller = _add_controller(builder, scenario, controller_config, plant)
    # Add the head depth camera, where the controller perceives.
    if _perceives(controller_config):
        sources["depth_image"] = _add_depth_camera(builder, scenario, plant)
    # Connect every controller input to its source.
    _connect_controller_inputs(builder, controller, sources)
    # Add the motor drivers, from the controller's motor command to the plant's actuation.
    drivers = _add_motor_drivers(builder, scenario, plant, controller)
    # Add the fall monitor (on the plant's ground truth).
    fall_monitor = _add_fall_monitor(builder, scenario, plant)
    # Add the loggers the report and --logs read.
    state_logger, loggers = _add_loggers(
        builder, controller_config, plant, sources, drivers, controller, log_period
    )
    # Add the visualisation: the terrain-map overlay, the camera and the Meshcat visualizer.
    visualizer, follow_camera = _add_visualization(
        builder, scenario, controller_config, plant, controller, meshcat
    )
    diagram = builder.Build()
    diagram.set_name("quad_drake_sim")
    return SimulationDiagram(
        diagram=diagram,
        plant=plant.plant,
        scene_graph=plant.scene_graph,
        model_instance=plant.model_instance,
        robot=plant.robot,
        index_maps=plant.index_maps,
        terrain=scenario.terrain,
        state_logger=state_logger,
        fall_monitor=fall_monitor,
        controller=controller,
        visualizer=visualizer,
        follow_camera=follow_camera,
        loggers=loggers,
    )


def _add_plant(builder, scenario: Scenario) -> _Plant:
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    robot = Robot(scenario.robot)
    instance = add_robot_to_plant(plant, scene_graph, robot, friction=scenario.friction)
    scenario.terrain.add_to_plant(plant, scenario.friction)
    # A payload is part of the robot's body, so it is welded on before Finalize.
    add_payloads(plant, instance, robot.trunk_body_name, scenario.disturbances)
    plant.Finalize()
    return _Plant(
        plant=plant,
        scene_graph=scene_graph,
        model_instance=instance,
        robot=robot,
        index_maps=IndexMaps(robot=robot, plant=plant, model_instance=instance),
    )


def _add_pushes(builder, scenario: Scenario, plant: _Plant):
    """The !Push disturbances, into the plant's applied spatial force input."""
    pushes = [d for d in scenario.disturbances if isinstance(d, Push)]
    if not pushes:
        return
    source = builder.AddSystem(
        PushSource(
            plant=plant.plant,
            model_instance=plant.model_instance,
            trunk_name=plant.robot.trunk_body_name,
            pushes=pushes,
        )
    )
    builder.Connect(
        source.applied_spatial_force_output, plant.plant.get_applied_spatial_force_input_port()
    )


def _add_sensors(builder, scenario: Scenario, plant: _Plant) -> dict:
    """{controller input name: output port} of the encoders, IMU and foot force sensors,
    and the plant's state (for the ground-truth estimator)."""
    encoders = builder.AddSystem(
        JointEncoders(index_maps=plant.index_maps, params=scenario.sensors.encoders)
    )
    builder.Connect(plant.plant.get_state_output_port(), encoders.plant_state_input)
    imu = add_imu(
        builder,
        plant=plant.plant,
        robot=plant.robot,
        index_maps=plant.index_maps,
        params=_biased_imu(scenario),
        dropouts=imu_dropouts(scenario.disturbances),
    )
    foot_forces = add_foot_force_sensors(
        builder,
        plant=plant.plant,
        model_instance=plant.model_instance,
        robot=plant.robot,
        params=scenario.sensors.foot_force,
        sample_period=scenario.sensors.imu.sample_period,
        dropouts=foot_dropouts(scenario.disturbances),
    )
    return {
        "joint_positions": encoders.joint_positions_output,
        "joint_velocities": encoders.joint_velocities_output,
        "imu_orientation": imu.orientation_output,
        "imu_angular_velocity": imu.angular_velocity_output,
        "imu_acceleration": imu.acceleration_output,
        "foot_forces": foot_forces.foot_forces_output,
        "plant_state": plant.plant.get_state_output_port(),
    }


def _biased_imu(scenario: Scenario):
    """The IMU's parameters with the !SensorBias offsets added to its own biases."""
    params = scenario.sensors.imu
    return dataclasses.replace(
        params,
        gyroscope_bias=list(
            np.add(params.gyroscope_bias, sensor_bias(scenario.disturbances, "gyroscope"))
        ),
        accelerometer_bias=list(
            np.add(params.accelerometer_bias, sensor_bias(scenario.disturbances, "accelerometer"))
        ),
    )


def _add_command_source(builder, scenario: Scenario, meshcat):
    """The command source's output port."""
    if isinstance(scenario.command, Teleop):
        if meshcat is None:
            raise ConfigError("command: !Teleop needs Meshcat (run apps/teleop.py or --meshcat)")
        command = builder.AddSystem(TeleopCommandSource(meshcat=meshcat, teleop=scenario.command))
    else:
        command = builder.AddSystem(ScriptedCommandSource(command=scenario.command))
    return command.command_output


def _add_controller(builder, scenario: Scenario, config: ControllerConfig, plant: _Plant):
    ground_truth = None
    if config.estimator == "ground_truth":
        ground_truth = GroundTruthEstimator(
            plant=plant.plant, model_instance=plant.model_instance, robot=plant.robot
        )
    return builder.AddSystem(
        make_controller_diagram(
            robot=plant.robot,
            config=config,
            start=_start_on_map(scenario, plant.robot),
            global_height_line=_global_height_line(scenario, config),
            ground_truth_estimator=ground_truth,
            camera=scenario.sensors.depth_camera,
            solver_failures={
                component: solver_failures(scenario.disturbances, component)
                for component in SOLVER_COMPONENTS
            },
        )
    )


def _perceives(config: ControllerConfig) -> bool:
    """Whether the controller builds the terrain map from the depth camera."""
    return config.perception and config.mode == "locomotion"


def _add_depth_camera(builder, scenario: Scenario, plant: _Plant):
    """The head depth camera's depth image output port."""
    camera = add_depth_camera(
        builder,
        plant=plant.plant,
        scene_graph=plant.scene_graph,
        body=plant.plant.GetBodyByName(plant.robot.floating_body_name, plant.model_instance),
        params=scenario.sensors.depth_camera,
    )
    return camera.depth_output


def _connect_controller_inputs(builder, controller, sources: dict):
    for index in range(controller.num_input_ports()):
        port = controller.get_input_port(index)
        builder.Connect(sources[port.get_name()], port)


def _add_motor_drivers(builder, scenario: Scenario, plant: _Plant, controller):
    drivers = builder.AddSystem(
        MotorDrivers(
            robot=plant.robot,
            index_maps=plant.index_maps,
            config=scenario.actuators,
            weakness=torque_fractions(scenario.disturbances),
        )
    )
    builder.Connect(controller.GetOutputPort("motor_command"), drivers.motor_command_input)
    builder.Connect(plant.plant.get_state_output_port(), drivers.plant_state_input)
    builder.Connect(
        drivers.actuation_output, plant.plant.get_actuation_input_port(plant.model_instance)
    )
    return drivers


def _add_fall_monitor(builder, scenario: Scenario, plant: _Plant) -> FallMonitor:
    fall_monitor = builder.AddSystem(
        FallMonitor(
            plant=plant.plant,
            model_instance=plant.model_instance,
            index_maps=plant.index_maps,
            terrain=scenario.terrain,
            criteria=scenario.fall,
        )
    )
    builder.Connect(plant.plant.get_state_output_port(), fall_monitor.plant_state_input)
    builder.Connect(
        plant.plant.get_contact_results_output_port(), fall_monitor.contact_results_input
    )
    return fall_monitor


def _add_loggers(
    builder,
    config: ControllerConfig,
    plant: _Plant,
    sources: dict,
    drivers,
    controller,
    log_period: float,
):
    """(the plant state's logger, {name: logger} of the other signals)."""
    state_logger = LogVectorOutput(plant.plant.get_state_output_port(), builder, log_period)
    state_logger.set_name("state_logger")
    loggers = {
        "command": LogVectorOutput(sources["command"], builder, log_period),
        "foot_forces": LogVectorOutput(sources["foot_forces"], builder, log_period),
        "actuation": LogVectorOutput(drivers.actuation_output, builder, log_period),
    }
    if config.mode == "locomotion":
        names = [
            "reference_trajectory",
            "estimated_base_state",
            "mpc_statistics",
            "planned_contact",
            "swing_progress",
            "detected_contact",
            "footholds",
            "mpc_foot_forces",
            "predicted_trajectory",
            "foot_references",
            "safety_status",
        ]
        if config.wbic:
            names.append("wbic_statistics")
        if config.mass.enabled:
            names.append("mass_scale")
        if config.stair_model.enabled:
            names.append("flight")
        for name in names:
            loggers[name] = LogVectorOutput(controller.GetOutputPort(name), builder, log_period)
    for name, logger in loggers.items():
        logger.set_name(f"{name}_logger")
    return state_logger, loggers


def _add_visualization(
    builder, scenario: Scenario, config: ControllerConfig, plant: _Plant, controller, meshcat
):
    """(the Meshcat visualizer, the camera that follows the robot), None without Meshcat
    (and the camera None when turned off), after the terrain-map overlay where the
    controller has a map (the camera's, or the stair model's from the feet)."""
    if meshcat is None:
        return None, None
    camera = None
    if scenario.visualization.follow_camera.enabled:
        camera = builder.AddSystem(
            FollowCamera(
                meshcat=meshcat,
                index_maps=plant.index_maps,
                params=scenario.visualization.follow_camera,
                period=scenario.visualization.publish_period,
            )
        )
        builder.Connect(plant.plant.get_state_output_port(), camera.plant_state_input)
    if config.mode == "locomotion" and config.maps_terrain:
        overlay = builder.AddSystem(TerrainMapVisualizer(meshcat=meshcat))
        builder.Connect(controller.GetOutputPort("terrain_map"), overlay.terrain_map_input)
        builder.Connect(controller.GetOutputPort("footholds"), overlay.footholds_input)
        builder.Connect(
            controller.GetOutputPort("planned_footholds"), overlay.planned_footholds_input
        )
        builder.Connect(controller.GetOutputPort("walking_plane"), overlay.walking_plane_input)
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder,
        plant.scene_graph,
        meshcat,
        MeshcatVisualizerParams(
            publish_period=scenario.visualization.publish_period, role=Role.kIllustration
        ),
    )
    return visualizer, camera


def load_heuristics(heuristics_file: str, *, robot_name: str) -> PitchRollHeuristics:
    """The identified velocity heuristics: "robot" = models/<robot>/heuristics.yaml (written
    by apps/identify_heuristics.py --write-model), else the file at that path."""
    path = (
        MODELS_DIR / robot_name / "heuristics.yaml"
        if heuristics_file == "robot"
        else Path(heuristics_file)
    )
    if not path.is_absolute() and not path.exists():
        path = MODELS_DIR.parent / path  # relative to the project, from anywhere
    if not path.exists():
        raise ConfigError(
            f"controller.heuristics_file: {path} does not exist (write it with "
            f"python apps/identify_heuristics.py --write-model --scenario-text "
            f"'robot: {{name: {robot_name}}}', or set heuristics_file: '' to "
            "use controller.heuristics)"
        )
    heuristics = load_typed(schema=PitchRollHeuristics, data=path.read_text())
    try:
        heuristics.validate(prefix=f"{path}")
    except ValueError as error:
        raise ConfigError(str(error)) from None
    return heuristics


def _resolved_controller(scenario: Scenario) -> ControllerConfig:
    """The controller config that runs: baseline resolved, the identified heuristics
    loaded."""
    config = scenario.controller.resolved()
    if config.pitch_roll_heuristics and config.heuristics_file:
        config = dataclasses.replace(
            config,
            heuristics=load_heuristics(config.heuristics_file, robot_name=scenario.robot.name),
        )
    return config


def _start_on_map(scenario: Scenario, robot) -> StartOnMap:
    """Where the robot starts (the one thing a real robot is told too: its start pose on the
    map): the scenario's initial x, y and the terrain under its lowest foot."""
    X_WB, _ = initial_configuration(robot, scenario.terrain, scenario.initial_state)
    p_WF = X_WB.multiply(robot.nominal_p_BF.T).T
    ground = scenario.terrain.height_at(p_WF[:, 0], p_WF[:, 1])
    return StartOnMap(
        x=scenario.initial_state.x, y=scenario.initial_state.y, ground_height=float(ground.min())
    )


def _global_height_line(scenario: Scenario, config: ControllerConfig):
    """The known flight's ground line (paper Fig. 4: a prior on an obstacle of known
    geometry), where the heuristic is on."""
    if not config.global_height_heuristic:
        return None
    if not isinstance(scenario.terrain, Stairs):
        raise ConfigError(
            "controller.global_height_heuristic: needs a !Stairs terrain (the "
            "ground line is fitted to its heights)"
        )
    return fit_global_height_line(scenario.terrain)
