"""The controller Diagram: sensor signals in, motor command out (DESIGN.md section 1).

It sees only what the real robot provides (joint encoders, IMU, foot pressure sensors and
the operator's command), never the plant's context, so the same Diagram could be driven by
hardware. The one exception is the `ground_truth` estimator mode for ablations, which takes
the plant state and is named as such in reports. The pipeline reads top to bottom in
`make_controller_diagram`.
"""

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from quad_drake.control.convex_mpc import ConvexMpc, ConvexMpcParams
from quad_drake.control.leg_controller import LegController, LegControllerParams
from quad_drake.control.stand_controller import StandController, StandControllerParams
from quad_drake.control.whole_body_controller import (
    WholeBodyController,
    WholeBodyControllerParams,
)
from quad_drake.estimation.contact_detector import ContactDetector, ContactDetectorParams
from quad_drake.estimation.linear_kalman_filter import (
    LinearKalmanFilter,
    LinearKalmanFilterParams,
)
from quad_drake.estimation.mass_estimator import MassEstimator, MassEstimatorParams
from quad_drake.gait.gait_scheduler import GaitScheduler, GaitSchedulerParams
from quad_drake.planning.body_reference import BodyReference, BodyReferenceParams
from quad_drake.planning.footstep_planner import FootstepPlanner, FootstepPlannerParams
from quad_drake.planning.global_height import GlobalHeightLine
from quad_drake.planning.speed_limit import SpeedLimitParams, TerrainSpeedLimit
from quad_drake.planning.walking_plane import PitchRollHeuristics
from quad_drake.terrain.terrain_map import TerrainMapParams
from quad_drake.terrain.terrain_mapper import TerrainMapper

CONTROLLER_MODES = ("locomotion", "stand")


@dataclasses.dataclass
class GaitTiming:
    """cycle_duration [s] of the gait (trot: 0.3 = 10 MPC steps of 30 ms); start_time [s]:
    the robot stands (all legs in stance) before it; period [s]: scheduler tick;
    early_contact_min_progress: with early contact, a touchdown is believed from this swing
    progress on (earlier, a loaded sensor is the foot leaving the ground);
    late_contact_min_progress: with early contact, a stance leg that senses no contact from
    this stance progress on reaches down for the ground (paper 3.5, the opposite case);
    touchdown_only_descending: with early contact, a contact counts as a touchdown only
    while the leg's swing reference is not rising (ours: rising, the foot has met a riser);
    touchdown_on_mapped_ground: with early contact and perception, only where the terrain
    map's ground is under the foot (ours: footstep.touchdown_tolerance; a foot caught on a
    step's nose is no touchdown);
    liftoff_max_wait [s]: with early contact, a leg at its scheduled lift-off stays in
    stance, up to this long, while a leg the gait has in stance after it senses no contact
    (ours; 0 = off)."""

    cycle_duration: float = 0.3
    start_time: float = 1.0
    period: float = 0.002
    early_contact_min_progress: float = 0.5
    late_contact_min_progress: float = 0.2
    touchdown_only_descending: bool = False
    touchdown_on_mapped_ground: bool = False
    liftoff_max_wait: float = 0.0
ESTIMATORS = ("kalman", "ground_truth")

# The controller Diagram's ports (sensor signals and the operator command in).
SENSOR_INPUTS = ("joint_positions", "joint_velocities", "imu_orientation",
                 "imu_angular_velocity", "imu_acceleration", "foot_forces", "command")


@dataclasses.dataclass
class ControllerConfig:
    """Which controller, and every component's parameters.

    mode: locomotion (estimator, gait, MPC, legs) or stand (F1's joint-space stand).
    gait: the gait run after `schedule.start_time` (quad_drake.gait.gaits).
    wbic: joint torques from the whole-body impulse controller (eq. 5, `whole_body`
        parameters) instead of the leg controller's swing impedance and stance J^T f
        (`legs` parameters). Default on: on the A1 it tracks better in every measured
        scenario (trot_flat pitch rms 0.005 vs 0.090 rad; apps/bench.py wbic).
    early_contact: a swing leg whose foot sensor reports contact enters stance at once
        (paper eq. 9, gait_scheduler; the contact detector binarises the sensor, 3.4), and
        a stance leg that senses no contact reaches down for the ground (3.5).
    walking_plane: body height, pitch and roll from the local walking plane (paper eq.
        6-8) instead of a level body at the nominal height above the stance feet.
    pitch_roll_heuristics: add the velocity heuristics (paper 3.3) to the pitch and roll
        references, with the coefficients of `heuristics_file`: "robot" (default) the ones
        apps/identify_heuristics.py identified for this robot, models/<robot>/heuristics.yaml;
        a path, that file; "" the `heuristics` values given here.
    global_height_heuristic: body height and pitch from the known obstacle's ground line
        (paper Fig. 4, `global_height`; fitted to a !Stairs terrain when left unset).
    estimator: kalman (from the sensors) or ground_truth (the plant's state; ablations).
    perception: the head depth camera's elevation map (`terrain_map`, Fankhauser 2018) and
        foothold adaptation (paper 3.6-3.7, Fig. 7) in the footstep planner (F5); with
        `speed_limit.max_speed` set, the command is also slowed where the map shows steps
        (ours, planning/speed_limit.py).
    baseline: MIT's controller as the paper compares against (`controller: {baseline:
        true}` over any scenario): every modification below is switched off, whatever the
        other keys say (see `resolved`); timings, gains and the swing height stay.
    """

    mode: str = "locomotion"
    gait: str = "trot"
    wbic: bool = True
    early_contact: bool = False
    walking_plane: bool = False
    pitch_roll_heuristics: bool = False
    global_height_heuristic: bool = False
    estimator: str = "kalman"
    perception: bool = False
    baseline: bool = False
    stand: StandControllerParams = dataclasses.field(default_factory=StandControllerParams)
    schedule: GaitTiming = dataclasses.field(default_factory=GaitTiming)
    kalman: LinearKalmanFilterParams = dataclasses.field(
        default_factory=LinearKalmanFilterParams)
    body: BodyReferenceParams = dataclasses.field(default_factory=BodyReferenceParams)
    footstep: FootstepPlannerParams = dataclasses.field(default_factory=FootstepPlannerParams)
    mpc: ConvexMpcParams = dataclasses.field(default_factory=ConvexMpcParams)
    legs: LegControllerParams = dataclasses.field(default_factory=LegControllerParams)
    whole_body: WholeBodyControllerParams = dataclasses.field(
        default_factory=WholeBodyControllerParams)
    heuristics: PitchRollHeuristics = dataclasses.field(default_factory=PitchRollHeuristics)
    heuristics_file: str = "robot"
    global_height: GlobalHeightLine = dataclasses.field(default_factory=GlobalHeightLine)
    terrain_map: TerrainMapParams = dataclasses.field(default_factory=TerrainMapParams)
    contact: ContactDetectorParams = dataclasses.field(default_factory=ContactDetectorParams)
    speed_limit: SpeedLimitParams = dataclasses.field(default_factory=SpeedLimitParams)
    mass: MassEstimatorParams = dataclasses.field(default_factory=MassEstimatorParams)

    def validate(self):
        if self.mode not in CONTROLLER_MODES:
            raise ValueError(f"controller.mode: unknown mode '{self.mode}' "
                             f"(choose one of {', '.join(CONTROLLER_MODES)})")
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"controller.estimator: unknown estimator '{self.estimator}' "
                             f"(choose one of {', '.join(ESTIMATORS)})")
        for part in (self.stand, self.kalman, self.body, self.footstep, self.mpc, self.legs,
                     self.whole_body):
            part.validate()
        self.heuristics.validate()
        self.global_height.validate()
        self.terrain_map.validate()
        self.contact.validate()
        self.speed_limit.validate()
        self.mass.validate()
        if self.mass.enabled and self.mass.window_end > self.schedule.start_time:
            raise ValueError(
                f"controller.mass.window_end: the robot is weighed standing, so the window "
                f"must end by controller.schedule.start_time ({self.schedule.start_time} s), "
                f"got {self.mass.window_end}")
        if self.speed_limit.enabled and not self.perception:
            raise ValueError("controller.speed_limit.max_speed: needs controller.perception "
                             "(the limit reads the elevation map)")
        self.schedule_params().validate()

    def resolved(self) -> "ControllerConfig":
        """The configuration that runs: itself, or with `baseline` every modification off
        (the paper's four, and ours: follow-the-leader footholds at lift-off height, blocked
        swings, footholds moved along the body, the stumble reflex, the stairs swing profile, the terrain speed limit,
        the weighing; the lift-off wait goes with early
        contact)."""
        if not self.baseline:
            return self
        return dataclasses.replace(
            self, early_contact=False, walking_plane=False, pitch_roll_heuristics=False,
            global_height_heuristic=False,
            footstep=dataclasses.replace(self.footstep, follow_the_leader=False,
                                         foothold_height="stance_mean", blocked_distance=0.0,
                                         longitudinal_inset=0.0),
            speed_limit=dataclasses.replace(self.speed_limit, max_speed=0.0),
            mass=dataclasses.replace(self.mass, enabled=False),
            whole_body=dataclasses.replace(self.whole_body, stub_distance=0.0,
                                           lift_fraction=0.0,
                                           rise_fraction=0.5))

    def schedule_params(self) -> GaitSchedulerParams:
        """The scheduler's parameters, each from its one place in the YAML (controller.gait,
        controller.schedule, controller.mpc)."""
        return GaitSchedulerParams(
            gait=self.gait, cycle_duration=self.schedule.cycle_duration,
            start_time=self.schedule.start_time, period=self.schedule.period,
            mpc_dt=self.mpc.dt, horizon_steps=self.mpc.horizon_steps,
            early_contact_min_progress=self.schedule.early_contact_min_progress,
            late_contact_min_progress=self.schedule.late_contact_min_progress,
            liftoff_max_wait=self.schedule.liftoff_max_wait)


def _make_stand(builder, *, robot, config):
    stand = builder.AddSystem(StandController(robot=robot, params=config.stand))
    builder.ExportInput(stand.joint_positions_input, "joint_positions")
    builder.ExportInput(stand.joint_velocities_input, "joint_velocities")
    builder.ExportOutput(stand.motor_command_output, "motor_command")


def _make_locomotion(builder, *, robot, config, ground_truth_estimator=None, camera=None):
    connect = builder.Connect
    inputs = {}

    def export(name, *ports):
        """One exported controller input feeding every port given."""
        index = builder.ExportInput(ports[0], name)
        inputs[name] = index
        for port in ports[1:]:
            builder.ConnectInput(name, port)

    # 1. Which feet touch the ground (foot sensors, paper 3.4), and when each leg should
    #    (paper 3.5; with early contact, eq. 9, a sensed touchdown starts the stance).
    contact = builder.AddSystem(ContactDetector(robot=robot, params=config.contact))
    schedule = config.schedule_params()
    gait = builder.AddSystem(GaitScheduler(params=schedule,
                                           early_contact=config.early_contact,
                                           late_contact=config.early_contact))
    connect(contact.contact_output, gait.detected_contact_input)
    # 2. Where the body is (Kalman filter over legs and IMU; or ground truth for ablations).
    if ground_truth_estimator is None:
        estimator = builder.AddSystem(LinearKalmanFilter(robot=robot, params=config.kalman))
        connect(gait.contact_output, estimator.contact_input)
        connect(gait.stance_progress_output, estimator.stance_progress_input)
    else:
        estimator = builder.AddSystem(ground_truth_estimator)
    # 3. Where the body should go: the operator's command integrated over the horizon.
    body = builder.AddSystem(BodyReference(
        robot=robot, params=config.body, horizon_steps=config.mpc.horizon_steps,
        mpc_dt=config.mpc.dt, walking_plane=config.walking_plane,
        heuristics=config.heuristics if config.pitch_roll_heuristics else None,
        global_height=config.global_height if config.global_height_heuristic else None))
    connect(estimator.GetOutputPort("base_state"), body.base_state_input)
    connect(estimator.GetOutputPort("foot_positions"), body.foot_positions_input)
    connect(gait.contact_output, body.contact_input)
    # 4. Where the swing feet land (Raibert, eq. 10).
    footsteps = builder.AddSystem(FootstepPlanner(robot=robot, params=config.footstep,
                                                  terrain_map=config.perception))
    connect(estimator.GetOutputPort("base_state"), footsteps.base_state_input)
    connect(estimator.GetOutputPort("foot_positions"), footsteps.foot_positions_input)
    connect(gait.contact_output, footsteps.contact_input)
    connect(gait.swing_progress_output, footsteps.swing_progress_input)
    connect(gait.swing_duration_output, footsteps.swing_duration_input)
    connect(gait.stance_duration_output, footsteps.stance_duration_input)
    #    With perception: the head camera's elevation map moves them off edges (Fig. 7).
    if config.perception:
        mapper = builder.AddSystem(TerrainMapper(camera=camera, params=config.terrain_map))
        connect(estimator.GetOutputPort("base_state"), mapper.base_state_input)
        connect(estimator.GetOutputPort("foot_positions"), mapper.foot_positions_input)
        connect(mapper.terrain_map_output, footsteps.terrain_map_input)
        if config.early_contact and config.schedule.touchdown_on_mapped_ground:
            connect(footsteps.touchdown_gate_output, gait.touchdown_gate_input)
    # 5. The ground reaction forces over the horizon (convex MPC, eq. 1-4).
    mpc = builder.AddSystem(ConvexMpc(robot=robot, params=config.mpc))
    connect(body.mpc_state_output, mpc.base_state_input)
    connect(body.reference_trajectory_output, mpc.reference_trajectory_input)
    # Lever arms: stance feet where they are, swing feet where they will land (the MPC
    # plans their forces after touchdown).
    connect(footsteps.footholds_output, mpc.foot_positions_input)
    connect(gait.contact_table_output, mpc.contact_table_input)
    #    With the weighing (ours): the mass the robot measured while it stood.
    weighing = None
    if config.mass.enabled:
        weighing = builder.AddSystem(MassEstimator(robot=robot, params=config.mass))
        connect(contact.contact_output, weighing.contact_input)
        connect(weighing.mass_scale_output, mpc.mass_scale_input)
    # 6. Joint commands: whole-body impulse control (eq. 5), or swing impedance along the
    #    Bezier and stance -J^T f.
    if config.wbic:
        legs = builder.AddSystem(WholeBodyController(robot=robot, params=config.whole_body))
        connect(body.desired_state_output, legs.GetInputPort("body_reference"))
        connect(footsteps.swing_heights_output, legs.GetInputPort("swing_heights"))
        connect(footsteps.swing_lift_fractions_output,
                legs.GetInputPort("swing_lift_fractions"))
        if weighing is not None:
            connect(weighing.mass_scale_output, legs.GetInputPort("mass_scale"))
    else:
        legs = builder.AddSystem(LegController(robot=robot, params=config.legs))
    connect(estimator.GetOutputPort("base_state"), legs.GetInputPort("base_state"))
    connect(gait.contact_output, legs.GetInputPort("contact"))
    connect(gait.swing_progress_output, legs.GetInputPort("swing_progress"))
    connect(gait.swing_duration_output, legs.GetInputPort("swing_duration"))
    connect(footsteps.footholds_output, legs.GetInputPort("footholds"))
    connect(mpc.foot_forces_output, legs.GetInputPort("foot_forces"))
    if config.early_contact and config.schedule.touchdown_only_descending:
        # (A state output: the scheduler sees the last tick's reference, no loop.)
        connect(legs.GetOutputPort("swing_reference"), gait.swing_reference_input)

    export("joint_positions", legs.GetInputPort("joint_positions"),
           *([estimator.GetInputPort("joint_positions")] if ground_truth_estimator is None
             else []))
    export("joint_velocities", legs.GetInputPort("joint_velocities"),
           *([estimator.GetInputPort("joint_velocities")] if ground_truth_estimator is None
             else []))
    accelerometers = []
    if ground_truth_estimator is None:
        export("imu_orientation", estimator.imu_orientation_input)
        export("imu_angular_velocity", estimator.imu_angular_velocity_input)
        accelerometers.append(estimator.imu_acceleration_input)
    else:
        export("plant_state", estimator.GetInputPort("plant_state"))
    if weighing is not None:
        accelerometers.append(weighing.imu_acceleration_input)
    if accelerometers:
        export("imu_acceleration", *accelerometers)
    # The operator's command, through the terrain speed limit (optional, ours), to the body
    # reference and the footstep planner.
    command_consumers = [body.command_input, footsteps.command_input]
    if config.perception and config.speed_limit.enabled:
        # Slowed where the map shows steps.
        speed_limit = builder.AddSystem(TerrainSpeedLimit(params=config.speed_limit))
        connect(estimator.GetOutputPort("base_state"), speed_limit.base_state_input)
        connect(mapper.terrain_map_output, speed_limit.terrain_map_input)
        for port in command_consumers:
            connect(speed_limit.command_output, port)
        command_consumers = [speed_limit.command_input]
    export("command", *command_consumers)
    export("foot_forces", contact.foot_forces_input,
           *([] if weighing is None else [weighing.foot_forces_input]))
    if config.perception:
        export("depth_image", mapper.depth_input)
        builder.ExportOutput(mapper.terrain_map_output, "terrain_map")
    builder.ExportOutput(legs.GetOutputPort("motor_command"), "motor_command")
    builder.ExportOutput(gait.contact_output, "planned_contact")
    builder.ExportOutput(gait.swing_progress_output, "swing_progress")
    builder.ExportOutput(contact.contact_output, "detected_contact")
    builder.ExportOutput(estimator.GetOutputPort("base_state"), "estimated_base_state")
    builder.ExportOutput(mpc.statistics_output, "mpc_statistics")
    builder.ExportOutput(footsteps.footholds_output, "footholds")
    builder.ExportOutput(footsteps.planned_footholds_output, "planned_footholds")
    builder.ExportOutput(body.walking_plane_output, "walking_plane")
    builder.ExportOutput(body.reference_trajectory_output, "reference_trajectory")
    if config.wbic:
        builder.ExportOutput(legs.GetOutputPort("statistics"), "wbic_statistics")
    if weighing is not None:
        builder.ExportOutput(weighing.mass_scale_output, "mass_scale")


def make_controller_diagram(*, robot, config: ControllerConfig, ground_truth_estimator=None,
                            camera=None):
    """Builds the controller for `config`.

    Inputs (those the mode uses): joint_positions, joint_velocities (12, project order),
    imu_orientation (4), imu_angular_velocity (3), imu_acceleration (3), command (3); with
    the ground-truth estimator, plant_state instead of the IMU.
    Outputs: motor_command ([q_des, v_des, tau_ff], 36); locomotion also planned_contact,
    swing_progress, detected_contact, estimated_base_state, mpc_statistics, footholds,
    reference_trajectory; with controller.mass.enabled, mass_scale.
    """
    config = config.resolved()
    builder = DiagramBuilder()
    if config.mode == "stand":
        _make_stand(builder, robot=robot, config=config)
    else:
        if config.perception and camera is None:
            raise ValueError("controller.perception: needs the depth camera's parameters "
                             "(sensors.depth_camera)")
        _make_locomotion(builder, robot=robot, config=config,
                         ground_truth_estimator=ground_truth_estimator, camera=camera)
    diagram = builder.Build()
    diagram.set_name("controller")
    return diagram
