"""Scenarios: one `Scenario` dataclass, loaded from YAML, and the Diagram it describes.

Follows Drake's examples/hardware_sim: `load_scenario` reads a named scenario from
apps/scenarios.yaml (or another file), merges `--scenario-text` over it and validates it;
`make_diagram` builds the one Diagram (plant, sensors, controller, motor drivers,
monitors, visualisation) that simulation, analysis and export all use.
"""

import dataclasses
import typing
from pathlib import Path

import yaml
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from quad_drake import MODELS_DIR
from quad_drake.common.config_loading import ConfigError, dump_typed, load_typed
from quad_drake.common.parameters import require_finite
from quad_drake.control.controller_config import ControllerConfig
from quad_drake.control.controller_diagram import make_controller_diagram
from quad_drake.control.motor_drivers import MotorDriverConfig, MotorDrivers
from quad_drake.estimation.ground_truth import GroundTruthEstimator
from quad_drake.estimation.linear_kalman_filter import StartOnMap
from quad_drake.planning.commands import CommandVariant, ScriptedCommandSource, Stand, Teleop
from quad_drake.planning.global_height import fit_global_height_line
from quad_drake.planning.walking_plane import PitchRollHeuristics
from quad_drake.planning.teleop_command import TeleopCommandSource
from quad_drake.robot.drake_plant import add_robot_to_plant
from quad_drake.robot.index_maps import IndexMaps
from quad_drake.robot.model import Robot, RobotConfig
from quad_drake.sensors.depth_camera import DepthCameraParams, add_depth_camera
from quad_drake.sensors.foot_force import FootForceParams, add_foot_force_sensors
from quad_drake.sensors.imu import ImuParams, add_imu
from quad_drake.sensors.joint_encoders import JointEncoderParams, JointEncoders
from quad_drake.simulation.fall_monitor import FallCriteria, FallMonitor
from quad_drake.simulation.initial_state import InitialState, initial_configuration
from quad_drake.terrain.terrains import Flat, Stairs, TerrainError, TerrainVariant
from quad_drake.visualization.terrain_map_visualizer import TerrainMapVisualizer

DEFAULT_SCENARIO_FILE = Path(__file__).resolve().parent.parent / "apps" / "scenarios.yaml"


@dataclasses.dataclass
class SensorsConfig:
    encoders: JointEncoderParams = dataclasses.field(default_factory=JointEncoderParams)
    imu: ImuParams = dataclasses.field(default_factory=ImuParams)
    foot_force: FootForceParams = dataclasses.field(default_factory=FootForceParams)
    depth_camera: DepthCameraParams = dataclasses.field(default_factory=DepthCameraParams)


@dataclasses.dataclass
class VisualizationConfig:
    """publish_period [s]: Meshcat frame period (also the HTML replay's frame rate)."""

    publish_period: float = 1.0 / 32.0


def _default_plant_config():
    # 1 kHz, point contact, SAP's "similar" approximation (Drake 1.58 has no TAMSI). Not
    # "lagged": it bounds friction by a normal force from the previous step's state, so a
    # foot being loaded gets too little friction and one being unloaded too much (a tread
    # foot slid at zero friction under 37 N; tests/simulation/test_contact_friction.py).
    return MultibodyPlantConfig(time_step=0.001, contact_model="point",
                                discrete_contact_approximation="similar")


@dataclasses.dataclass
class Scenario:
    """Everything one simulation needs. Units SI; angles in degrees where named *_deg.

    friction: Coulomb coefficient of every terrain-robot contact.
    duration [s]: simulated time. seed: for every random choice (noise, sweeps).
    stop_on_fall: end the simulation at the first fall (the report says when and why).
    stop_on_success: on stairs, end the simulation once the base has stood past the goal
        (the last riser plus the success margin) for a second: a robot that made it
        should not then walk off the far end of the landing.
    plant_mass_scale: every robot link's mass (and so its inertia) in the simulated plant
        is multiplied by this; the controller keeps the URDF's model (model mismatch, as
        the success-rate sweep's mass +-10 %) unless it weighs itself (controller.mass).
    """

    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    terrain: TerrainVariant = dataclasses.field(default_factory=Flat)
    initial_state: InitialState = dataclasses.field(default_factory=InitialState)
    command: CommandVariant = dataclasses.field(default_factory=Stand)
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    sensors: SensorsConfig = dataclasses.field(default_factory=SensorsConfig)
    actuators: MotorDriverConfig = dataclasses.field(default_factory=MotorDriverConfig)
    friction: float = 0.8
    duration: float = 5.0
    seed: int = 0
    stop_on_fall: bool = True
    stop_on_success: bool = True
    plant_mass_scale: float = 1.0
    fall: FallCriteria = dataclasses.field(default_factory=FallCriteria)
    plant_config: MultibodyPlantConfig = dataclasses.field(default_factory=_default_plant_config)
    simulator_config: SimulatorConfig = dataclasses.field(default_factory=SimulatorConfig)
    visualization: VisualizationConfig = dataclasses.field(default_factory=VisualizationConfig)

    def validate(self):
        """Raises ConfigError naming the key of the first impossible value."""
        checks = [lambda: require_finite(self, ""), self.robot.validate,
                  self.terrain.validate, self.initial_state.validate, self.command.validate, self.controller.validate,
                  self.sensors.encoders.validate, self.sensors.imu.validate,
                  self.sensors.foot_force.validate, self.sensors.depth_camera.validate,
                  self.actuators.validate]
        for check in checks:
            try:
                check()
            except (TerrainError, ValueError) as error:
                raise ConfigError(str(error)) from None
        if not 0.5 <= self.plant_mass_scale <= 2.0:
            raise ConfigError(f"plant_mass_scale: must be in [0.5, 2], got {self.plant_mass_scale}")
        if not 0.0 < self.friction <= 3.0:
            raise ConfigError(f"friction: must be in (0, 3], got {self.friction}")
        if self.duration <= 0:
            raise ConfigError(f"duration: must be > 0, got {self.duration}")
        if self.plant_config.time_step <= 0:
            raise ConfigError("plant_config.time_step: must be > 0 (a discrete plant)")
        if self.plant_config.discrete_contact_approximation not in ("sap", "similar", "lagged"):
            raise ConfigError(
                "plant_config.discrete_contact_approximation: must be sap, similar or lagged "
                "(Drake 1.58's discrete solvers)")


def scenario_names(scenario_file: Path = DEFAULT_SCENARIO_FILE) -> typing.List[str]:
    with open(scenario_file) as stream:
        root = yaml.compose(stream, Loader=yaml.SafeLoader)
    return [key.value for key, _ in root.value]


def load_scenario(*, scenario_name: str, scenario_file=None, scenario_text: str = "") -> Scenario:
    """The named scenario from scenario_file, with scenario_text (YAML) merged over it."""
    path = Path(scenario_file) if scenario_file else DEFAULT_SCENARIO_FILE
    if not path.exists():
        raise ConfigError(f"--scenario-file: {path} does not exist")
    with open(path) as stream:
        try:
            root = yaml.compose(stream, Loader=yaml.SafeLoader)
        except yaml.YAMLError as error:
            raise ConfigError(f"{path}: not valid YAML ({error})") from None
    named = {key.value: value for key, value in (root.value if root else [])}
    if scenario_name not in named:
        raise ConfigError(f"--scenario: unknown scenario '{scenario_name}' in {path.name} "
                          f"(known: {', '.join(named)})")
    scenario = load_typed(schema=Scenario, data=yaml.serialize(named[scenario_name]))
    if scenario_text:
        scenario = load_typed(schema=Scenario, data=scenario_text, defaults=scenario)
    scenario.validate()
    return scenario


def named_scenario_yaml(name: str, body: str) -> str:
    """A scenario's YAML body (dump_typed) under `name`, as a scenario file holds it."""
    return f"{name}:\n" + "".join(f"  {line}\n" for line in body.splitlines())


def dump_scenario(scenario: Scenario, name: str) -> str:
    """The resolved scenario as YAML, under its name (loadable with --scenario-file)."""
    return named_scenario_yaml(name, dump_typed(scenario))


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
    visualizer: typing.Optional[object] = None
    loggers: typing.Dict[str, object] = dataclasses.field(default_factory=dict)
    """Signal logs for the report: command, reference (first MPC row), estimate, mpc."""


def load_heuristics(heuristics_file: str, *, robot_name: str) -> PitchRollHeuristics:
    """The identified velocity heuristics: "robot" = models/<robot>/heuristics.yaml (written
    by apps/identify_heuristics.py), else the file at that path."""
    path = (MODELS_DIR / robot_name / "heuristics.yaml" if heuristics_file == "robot"
            else Path(heuristics_file))
    if not path.is_absolute() and not path.exists():
        path = MODELS_DIR.parent / path  # relative to the project, from anywhere
    if not path.exists():
        raise ConfigError(f"controller.heuristics_file: {path} does not exist (write it with "
                          f"python apps/identify_heuristics.py --scenario-text "
                          f"'robot: {{name: {robot_name}}}', or set heuristics_file: '' to "
                          "use controller.heuristics)")
    heuristics = load_typed(schema=PitchRollHeuristics, data=path.read_text())
    try:
        heuristics.validate(prefix=f"{path}")
    except ValueError as error:
        raise ConfigError(str(error)) from None
    return heuristics


def _start_on_map(scenario: Scenario, robot) -> StartOnMap:
    """Where the robot starts (the one thing a real robot is told too: its start pose on the
    map): the scenario's initial x, y and the terrain under its lowest foot."""
    X_WB, _ = initial_configuration(robot, scenario.terrain, scenario.initial_state)
    p_WF = X_WB.multiply(robot.nominal_p_BF.T).T
    ground = scenario.terrain.height_at(p_WF[:, 0], p_WF[:, 1])
    return StartOnMap(x=scenario.initial_state.x, y=scenario.initial_state.y,
                      ground_height=float(ground.min()))


def _resolved_controller(scenario: Scenario) -> ControllerConfig:
    """The controller config that runs: baseline resolved, the identified heuristics
    loaded."""
    config = scenario.controller.resolved()
    if config.pitch_roll_heuristics and config.heuristics_file:
        config = dataclasses.replace(config, heuristics=load_heuristics(
            config.heuristics_file, robot_name=scenario.robot.name))
    return config


def _global_height_line(scenario: Scenario, config: ControllerConfig):
    """The known flight's ground line (paper Fig. 4: a prior on an obstacle of known
    geometry), where the heuristic is on."""
    if not config.global_height_heuristic:
        return None
    if not isinstance(scenario.terrain, Stairs):
        raise ConfigError("controller.global_height_heuristic: needs a !Stairs terrain (the "
                          "ground line is fitted to its heights)")
    return fit_global_height_line(scenario.terrain)


def make_diagram(scenario: Scenario, *, meshcat: typing.Optional[Meshcat] = None,
                 log_period: float = 0.01) -> SimulationDiagram:
    """Builds the scenario's Diagram (see DESIGN.md section 1)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    robot = Robot(scenario.robot)
    instance = add_robot_to_plant(plant, scene_graph, robot, friction=scenario.friction)
    scenario.terrain.add_to_plant(plant, scenario.friction)
    plant.Finalize()
    index_maps = IndexMaps(robot=robot, plant=plant, model_instance=instance)

    encoders = builder.AddSystem(
        JointEncoders(index_maps=index_maps, params=scenario.sensors.encoders))
    builder.Connect(plant.get_state_output_port(), encoders.plant_state_input)

    imu = add_imu(builder, plant=plant, robot=robot, index_maps=index_maps,
                  params=scenario.sensors.imu)
    foot_forces = add_foot_force_sensors(
        builder, plant=plant, model_instance=instance, robot=robot,
        params=scenario.sensors.foot_force, sample_period=scenario.sensors.imu.sample_period)
    if isinstance(scenario.command, Teleop):
        if meshcat is None:
            raise ConfigError("command: !Teleop needs Meshcat (run apps/teleop.py or --meshcat)")
        command = builder.AddSystem(TeleopCommandSource(meshcat=meshcat, teleop=scenario.command))
    else:
        command = builder.AddSystem(ScriptedCommandSource(command=scenario.command))

    controller_config = _resolved_controller(scenario)
    ground_truth = None
    if controller_config.estimator == "ground_truth":
        ground_truth = GroundTruthEstimator(plant=plant, model_instance=instance, robot=robot)
    controller = builder.AddSystem(make_controller_diagram(
        robot=robot, config=controller_config, start=_start_on_map(scenario, robot),
        global_height_line=_global_height_line(scenario, controller_config),
        ground_truth_estimator=ground_truth, camera=scenario.sensors.depth_camera))
    sources = {
        "joint_positions": encoders.joint_positions_output,
        "joint_velocities": encoders.joint_velocities_output,
        "imu_orientation": imu.orientation_output,
        "imu_angular_velocity": imu.angular_velocity_output,
        "imu_acceleration": imu.acceleration_output,
        "foot_forces": foot_forces.foot_forces_output,
        "command": command.command_output,
        "plant_state": plant.get_state_output_port(),
    }
    if controller_config.perception and controller_config.mode == "locomotion":
        camera = add_depth_camera(
            builder, plant=plant, scene_graph=scene_graph,
            body=plant.GetBodyByName(robot.floating_body_name, instance),
            params=scenario.sensors.depth_camera)
        sources["depth_image"] = camera.depth_output
    for index in range(controller.num_input_ports()):
        port = controller.get_input_port(index)
        builder.Connect(sources[port.get_name()], port)

    drivers = builder.AddSystem(MotorDrivers(robot=robot, index_maps=index_maps,
                                             config=scenario.actuators))
    builder.Connect(controller.GetOutputPort("motor_command"), drivers.motor_command_input)
    builder.Connect(plant.get_state_output_port(), drivers.plant_state_input)
    builder.Connect(drivers.actuation_output, plant.get_actuation_input_port(instance))

    fall_monitor = builder.AddSystem(FallMonitor(
        plant=plant, model_instance=instance, index_maps=index_maps,
        terrain=scenario.terrain, criteria=scenario.fall))
    builder.Connect(plant.get_state_output_port(), fall_monitor.plant_state_input)
    builder.Connect(plant.get_contact_results_output_port(), fall_monitor.contact_results_input)

    state_logger = LogVectorOutput(plant.get_state_output_port(), builder, log_period)
    state_logger.set_name("state_logger")
    loggers = {"command": LogVectorOutput(command.command_output, builder, log_period),
               "foot_forces": LogVectorOutput(foot_forces.foot_forces_output, builder,
                                              log_period),
               "actuation": LogVectorOutput(drivers.actuation_output, builder, log_period)}
    if scenario.controller.mode == "locomotion":
        names = ["reference_trajectory", "estimated_base_state", "mpc_statistics",
                 "planned_contact", "swing_progress", "detected_contact", "footholds"]
        if scenario.controller.wbic:
            names.append("wbic_statistics")
        if controller_config.mass.enabled:
            names.append("mass_scale")
        for name in names:
            loggers[name] = LogVectorOutput(controller.GetOutputPort(name), builder, log_period)
    for name, logger in loggers.items():
        logger.set_name(f"{name}_logger")

    visualizer = None
    if meshcat is not None and controller_config.perception \
            and controller_config.mode == "locomotion":
        overlay = builder.AddSystem(TerrainMapVisualizer(meshcat=meshcat))
        builder.Connect(controller.GetOutputPort("terrain_map"), overlay.terrain_map_input)
        builder.Connect(controller.GetOutputPort("footholds"), overlay.footholds_input)
        builder.Connect(controller.GetOutputPort("planned_footholds"),
                        overlay.planned_footholds_input)
        builder.Connect(controller.GetOutputPort("walking_plane"), overlay.walking_plane_input)
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat,
            MeshcatVisualizerParams(publish_period=scenario.visualization.publish_period,
                                    role=Role.kIllustration))
    diagram = builder.Build()
    diagram.set_name("quad_drake_sim")
    return SimulationDiagram(
        diagram=diagram, plant=plant, scene_graph=scene_graph, model_instance=instance,
        robot=robot, index_maps=index_maps, terrain=scenario.terrain,
        state_logger=state_logger, fall_monitor=fall_monitor, controller=controller,
        visualizer=visualizer, loggers=loggers)
