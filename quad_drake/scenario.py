"""Scenarios: one `Scenario` dataclass, loaded from YAML. Configuration only.

Follows Drake's examples/hardware_sim: `load_scenario` reads a named scenario from
apps/scenarios.yaml (or another file), merges `--scenario-text` over it and validates it;
`dump_scenario` writes one back. The Diagram a scenario describes is built by
quad_drake.simulation.diagram_builder.make_diagram (this module imports the components'
configuration types only, never quad_drake.simulation).
"""

import dataclasses
from pathlib import Path

import yaml
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from quad_drake.common.config_loading import ConfigError, YamlLoader, dump_typed, load_typed
from quad_drake.common.parameters import require_finite
from quad_drake.control.controller_config import ControllerConfig
from quad_drake.control.motor_drivers import MotorDriverConfig
from quad_drake.monitoring.fall_monitor import FallCriteria
from quad_drake.planning.commands import CommandVariant, Stand
from quad_drake.robot.initial_state import InitialState
from quad_drake.robot.model import RobotConfig, urdf_link_names
from quad_drake.sensors.depth_camera import DepthCameraParams
from quad_drake.sensors.foot_force import FootForceParams
from quad_drake.sensors.imu import ImuParams
from quad_drake.sensors.joint_encoders import JointEncoderParams
from quad_drake.simulation.disturbances import DisturbanceVariant, validate_disturbances
from quad_drake.terrain.terrains import Flat, TerrainError, TerrainVariant
from quad_drake.visualization.follow_camera import FollowCameraParams

DEFAULT_SCENARIO_FILE = Path(__file__).resolve().parent.parent / "apps" / "scenarios.yaml"


@dataclasses.dataclass
class SensorsConfig:
    encoders: JointEncoderParams = dataclasses.field(default_factory=JointEncoderParams)
    imu: ImuParams = dataclasses.field(default_factory=ImuParams)
    foot_force: FootForceParams = dataclasses.field(default_factory=FootForceParams)
    depth_camera: DepthCameraParams = dataclasses.field(default_factory=DepthCameraParams)


@dataclasses.dataclass
class VisualizationConfig:
    """publish_period [s]: Meshcat frame period (also the HTML replay's frame rate);
    follow_camera: the camera that keeps the robot framed (visualization/follow_camera.py)."""

    publish_period: float = 1.0 / 32.0
    follow_camera: FollowCameraParams = dataclasses.field(default_factory=FollowCameraParams)

    def validate(self):
        if not self.publish_period > 0:
            raise ValueError(
                f"visualization.publish_period: must be > 0 s, got {self.publish_period}"
            )
        self.follow_camera.validate()


def _default_plant_config():
    # 1 kHz, point contact, SAP's "similar" approximation (Drake 1.58 has no TAMSI). Not
    # "lagged": it bounds friction by a normal force from the previous step's state, so a
    # foot being loaded gets too little friction and one being unloaded too much (a tread
    # foot slid at zero friction under 37 N; tests/simulation/test_contact_friction.py).
    return MultibodyPlantConfig(
        time_step=0.001, contact_model="point", discrete_contact_approximation="similar"
    )


@dataclasses.dataclass
class Scenario:
    """Everything one simulation needs. Units SI; angles in degrees where named *_deg."""

    # Which robot: a1, go1 or go2 (models/<name>/).
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    # The ground, chosen by tag (!Flat, !Stairs, !Step, !Slope).
    terrain: TerrainVariant = dataclasses.field(default_factory=Flat)
    # Where and how the robot starts: base x, y, yaw and its crouch.
    initial_state: InitialState = dataclasses.field(default_factory=InitialState)
    # The operator's command, chosen by tag (!Stand, !ConstantVelocity, !VelocitySchedule,
    # !Teleop).
    command: CommandVariant = dataclasses.field(default_factory=Stand)
    # The controller and every one of its components' parameters.
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    # The sensor models: joint encoders, IMU, foot force sensors, head depth camera.
    sensors: SensorsConfig = dataclasses.field(default_factory=SensorsConfig)
    # The motor drivers between the controller's command and the plant's actuation: the
    # fraction of the URDF torque limits they allow.
    actuators: MotorDriverConfig = dataclasses.field(default_factory=MotorDriverConfig)
    # Coulomb coefficient of every terrain-robot contact.
    friction: float = 0.8
    # Simulated time [s].
    duration: float = 5.0
    # Seed of every random choice (sensor noise, sweeps).
    seed: int = 0
    # End the simulation at the first fall (the report says when and why).
    stop_on_fall: bool = True
    # On stairs, end the simulation once the base has stood past the goal (the last riser
    # plus the success margin) for a second: a robot that made it should not then walk off
    # the far end of the landing.
    stop_on_success: bool = True
    # Every robot link's mass (and so its inertia) in the simulated plant is multiplied by
    # this; the controller keeps the URDF's model (model mismatch, as the success-rate
    # sweep's mass +-10 %) unless it weighs itself (controller.mass).
    plant_mass_scale: float = 1.0
    # What counts as a fall: the tilt and base-height limits and how often they are checked
    # (bodies touching the terrain are always one; quad_drake/monitoring/fall_monitor.py).
    fall: FallCriteria = dataclasses.field(default_factory=FallCriteria)
    # What is done to the robot: pushes, payloads, sensor and motor faults, solver failures
    # (!Push, !Payload, !SensorDropout, !SensorBias, !MotorWeakness, !SolverFailure:
    # simulation/disturbances.py).
    disturbances: list[DisturbanceVariant] = dataclasses.field(default_factory=list)
    # Drake's MultibodyPlant: time step and contact model.
    plant_config: MultibodyPlantConfig = dataclasses.field(default_factory=_default_plant_config)
    # Drake's Simulator: integration scheme, step and accuracy (ApplySimulatorConfig).
    simulator_config: SimulatorConfig = dataclasses.field(default_factory=SimulatorConfig)
    # The Meshcat view and replay.
    visualization: VisualizationConfig = dataclasses.field(default_factory=VisualizationConfig)

    def validate(self):
        """Raises ConfigError naming the key of the first impossible value."""
        checks = [
            lambda: require_finite(self, ""),
            self.robot.validate,
            self.terrain.validate,
            self.initial_state.validate,
            self.command.validate,
            self.controller.validate,
            self.sensors.encoders.validate,
            self.sensors.imu.validate,
            self.sensors.foot_force.validate,
            self.sensors.depth_camera.validate,
            self.actuators.validate,
            self.visualization.validate,
            lambda: validate_disturbances(self.disturbances, urdf_link_names(self.robot.name)),
        ]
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
        if self.plant_config.time_step > self.controller.period:
            # The motor drivers' joint PD runs at the plant's step, and the controller's
            # commands reach the plant only at its steps: a step longer than the
            # controller's period is not the robot this project models (and at 0.5 s the
            # contact blows up without a word).
            raise ConfigError(
                f"plant_config.time_step: at most controller.period "
                f"({self.controller.period:g} s), got {self.plant_config.time_step:g}"
            )
        if self.plant_config.discrete_contact_approximation not in ("sap", "similar", "lagged"):
            raise ConfigError(
                "plant_config.discrete_contact_approximation: must be sap, similar or lagged "
                "(Drake 1.58's discrete solvers)"
            )


def scenario_names(scenario_file: Path = DEFAULT_SCENARIO_FILE) -> list[str]:
    with open(scenario_file) as stream:
        root = yaml.compose(stream, Loader=YamlLoader)
    return [key.value for key, _ in root.value]


def load_scenario(*, scenario_name: str, scenario_file=None, scenario_text: str = "") -> Scenario:
    """The named scenario from scenario_file, with scenario_text (YAML) merged over it."""
    path = Path(scenario_file) if scenario_file else DEFAULT_SCENARIO_FILE
    if not path.exists():
        raise ConfigError(f"--scenario-file: {path} does not exist")
    if not path.is_file():
        raise ConfigError(f"--scenario-file: {path} is not a file")
    try:
        with open(path) as stream:
            root = yaml.compose(stream, Loader=YamlLoader)
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        raise ConfigError(f"--scenario-file: {path} is not valid YAML ({error})") from None
    except OSError as error:
        raise ConfigError(f"--scenario-file: {path} cannot be read ({error.strerror})") from None
    if root is not None and not isinstance(root, yaml.MappingNode):
        raise ConfigError(
            f"--scenario-file: {path} must map scenario names to scenarios, not hold a "
            f"{'list' if isinstance(root, yaml.SequenceNode) else 'single value'}"
        )
    named = {key.value: value for key, value in (root.value if root else [])}
    if scenario_name not in named:
        raise ConfigError(
            f"--scenario: unknown scenario '{scenario_name}' in {path.name} "
            f"(known: {', '.join(named)})"
        )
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
