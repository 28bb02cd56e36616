"""The controller's configuration (YAML key `controller`): which controller, its one rate,
the force limits its MPC and WBIC share, and one parameter dataclass per component."""

import copy
import dataclasses
from pathlib import Path

from quad_drake.common.config_loading import load_typed
from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.control.contact_force_limits import ContactForceLimits
from quad_drake.control.leg_controller import LegControllerParams
from quad_drake.control.mpc_model import ConvexMpcParams
from quad_drake.control.safe_stand import SafeStandParams
from quad_drake.control.stand_controller import StandControllerParams
from quad_drake.control.swing_controller import SwingParams
from quad_drake.control.whole_body_controller import WholeBodyControllerParams
from quad_drake.estimation.contact_detector import ContactDetectorParams
from quad_drake.estimation.linear_kalman_filter import LinearKalmanFilterParams
from quad_drake.estimation.mass_estimator import MassEstimatorParams
from quad_drake.gait.gait_scheduler import GaitSchedulerParams
from quad_drake.planning.body_reference import BodyReferenceParams
from quad_drake.planning.footstep_planner import FootstepPlannerParams
from quad_drake.planning.pitch_roll_heuristics import PitchRollHeuristics
from quad_drake.planning.speed_limit import SpeedLimitParams
from quad_drake.terrain.stair_model import StairModelParams
from quad_drake.terrain.terrain_map import TerrainMapParams

CONTROLLER_MODES = ("locomotion", "stand")
ESTIMATORS = ("kalman", "ground_truth")

BASELINE_FILE = Path(__file__).resolve().parent / "baseline.yaml"
"""The keys `baseline: true` lays over the controller (MIT's controller, as data)."""


@dataclasses.dataclass
class GaitTiming:
    """The gait's timing (YAML key controller.schedule).

    cycle_duration [s]: the gait's cycle (trot: 0.3 = 10 MPC steps of 30 ms).
    start_time [s]: the robot stands (all legs in stance) before it.
    early_contact_min_progress: with early contact, a touchdown is believed from this swing
        progress on (earlier, a loaded sensor is the foot leaving the ground).
    late_contact_min_progress: with early contact, a stance leg that senses no contact from
        this stance progress on reaches down for the ground (paper 3.5).
    touchdown_only_descending: with early contact, a contact counts as a touchdown only
        while the leg's swing reference is not rising (ours).
    touchdown_on_mapped_ground: with early contact and perception, only where the terrain
        map's ground is under the foot (ours; planning/footstep_planner.py).
    liftoff_max_wait [s]: with early contact, a leg at its scheduled lift-off stays in
        stance, up to this long, while a leg the gait has in stance after it senses no
        contact (ours; 0 = off).
    """

    cycle_duration: float = parameter(0.3, greater_than=0.0, unit="s")
    start_time: float = parameter(1.0, minimum=0.0, unit="s")
    early_contact_min_progress: float = parameter(0.5, minimum=0.0, maximum=1.0)
    late_contact_min_progress: float = parameter(0.2, minimum=0.0, maximum=1.0)
    touchdown_only_descending: bool = False
    touchdown_on_mapped_ground: bool = False
    liftoff_max_wait: float = parameter(0.0, minimum=0.0, unit="s")


@dataclasses.dataclass
class ControllerConfig:
    """Which controller, and every component's parameters.

    mode: locomotion (estimator, gait, MPC, legs) or stand (the joint-space stand).
    gait: the gait run after `schedule.start_time` (quad_drake.gait.gaits).
    period [s]: the rate of every 500 Hz component (the MPC re-plans every mpc.dt).
    wbic: joint torques from the whole-body impulse controller (eq. 5, `whole_body`) instead
        of MIT's swing impedance and stance J^T f (`legs`); both follow `swing`.
    early_contact: a swing leg whose foot senses contact enters stance at once (paper eq.
        9), and a stance leg that senses none reaches down for the ground (3.5).
    walking_plane: body height, pitch and roll from the walking plane (paper eq. 6-8).
    pitch_roll_heuristics: add the velocity heuristics (paper 3.3) to the pitch and roll
        references, with the coefficients of `heuristics_file`: "robot" the ones identified
        for this robot (models/<robot>/heuristics.yaml); a path, that file; "" `heuristics`.
    global_height_heuristic: body height and pitch from the known obstacle's ground line
        (paper Fig. 4), fitted to the scenario's !Stairs terrain.
    estimator: kalman (from the sensors) or ground_truth (the plant's state; ablations).
    perception: the head depth camera's elevation map (`terrain_map`) and foothold
        adaptation (paper 3.6-3.7, Fig. 7); with speed_limit.max_speed, slower on steps.
    stair_model: blind, the flight learnt from the feet, as the same map (ours, F8).
    baseline: MIT's controller as the paper compares against: control/baseline.yaml is laid
        over the other keys (`resolved`).
    force_limits: the contact force limits the MPC and the WBIC share.
    safe_stand: when a solver's failure hands the legs over to a stand (control/safe_stand.py).
    """

    mode: str = "locomotion"
    gait: str = "trot"
    period: float = parameter(CONTROL_PERIOD, greater_than=0.0, maximum=0.02, unit="s")
    wbic: bool = True
    early_contact: bool = False
    walking_plane: bool = False
    pitch_roll_heuristics: bool = False
    global_height_heuristic: bool = False
    estimator: str = "kalman"
    perception: bool = False
    baseline: bool = False
    force_limits: ContactForceLimits = dataclasses.field(default_factory=ContactForceLimits)
    swing: SwingParams = dataclasses.field(default_factory=SwingParams)
    stand: StandControllerParams = dataclasses.field(default_factory=StandControllerParams)
    schedule: GaitTiming = dataclasses.field(default_factory=GaitTiming)
    kalman: LinearKalmanFilterParams = dataclasses.field(default_factory=LinearKalmanFilterParams)
    body: BodyReferenceParams = dataclasses.field(default_factory=BodyReferenceParams)
    footstep: FootstepPlannerParams = dataclasses.field(default_factory=FootstepPlannerParams)
    mpc: ConvexMpcParams = dataclasses.field(default_factory=ConvexMpcParams)
    legs: LegControllerParams = dataclasses.field(default_factory=LegControllerParams)
    whole_body: WholeBodyControllerParams = dataclasses.field(
        default_factory=WholeBodyControllerParams
    )
    heuristics: PitchRollHeuristics = dataclasses.field(default_factory=PitchRollHeuristics)
    heuristics_file: str = "robot"
    terrain_map: TerrainMapParams = dataclasses.field(default_factory=TerrainMapParams)
    contact: ContactDetectorParams = dataclasses.field(default_factory=ContactDetectorParams)
    speed_limit: SpeedLimitParams = dataclasses.field(default_factory=SpeedLimitParams)
    mass: MassEstimatorParams = dataclasses.field(default_factory=MassEstimatorParams)
    safe_stand: SafeStandParams = dataclasses.field(default_factory=SafeStandParams)
    stair_model: StairModelParams = dataclasses.field(default_factory=StairModelParams)

    def validate(self):
        if self.mode not in CONTROLLER_MODES:
            raise ValueError(
                f"controller.mode: unknown mode '{self.mode}' "
                f"(choose one of {', '.join(CONTROLLER_MODES)})"
            )
        if self.estimator not in ESTIMATORS:
            raise ValueError(
                f"controller.estimator: unknown estimator '{self.estimator}' "
                f"(choose one of {', '.join(ESTIMATORS)})"
            )
        validate_fields(self, "controller.")
        for part in (
            self.force_limits,
            self.swing,
            self.stand,
            self.kalman,
            self.body,
            self.footstep,
            self.mpc,
            self.legs,
            self.whole_body,
            self.heuristics,
            self.terrain_map,
            self.contact,
            self.speed_limit,
            self.mass,
            self.safe_stand,
            self.stair_model,
        ):
            part.validate()
        horizon = self.mpc.horizon_steps * self.mpc.dt
        if self.safe_stand.max_solver_outage > horizon + 1e-9:
            raise ValueError(
                "controller.safe_stand.max_solver_outage: at most the MPC's horizon "
                f"(horizon_steps x dt = {horizon:g} s; past it the kept plan has no rows), "
                f"got {self.safe_stand.max_solver_outage:g}"
            )
        if self.speed_limit.enabled and not self.maps_terrain:
            raise ValueError(
                "controller.speed_limit.max_speed: needs controller.perception or "
                "controller.stair_model.enabled (the limit reads the elevation map)"
            )
        if self.perception and self.stair_model.enabled:
            raise ValueError(
                "controller.stair_model.enabled: the map comes from the camera "
                "(controller.perception) or from the feet, not both"
            )
        self.schedule_params().validate()

    @property
    def maps_terrain(self) -> bool:
        """Whether the planner has a terrain map: the camera's, or the stair model's."""
        return self.perception or self.stair_model.enabled

    def resolved(self) -> "ControllerConfig":
        """The configuration that runs: itself, or with `baseline` the keys of
        control/baseline.yaml laid over it (whatever the other keys say)."""
        if not self.baseline:
            return self
        return load_typed(
            schema=ControllerConfig,
            data=BASELINE_FILE.read_text(),
            defaults=copy.deepcopy(self),
            path="controller",
        )

    def schedule_params(self) -> GaitSchedulerParams:
        """The scheduler's parameters, each from its one place in the YAML (controller.gait,
        controller.period, controller.schedule, controller.mpc)."""
        return GaitSchedulerParams(
            gait=self.gait,
            cycle_duration=self.schedule.cycle_duration,
            start_time=self.schedule.start_time,
            period=self.period,
            mpc_dt=self.mpc.dt,
            horizon_steps=self.mpc.horizon_steps,
            early_contact_min_progress=self.schedule.early_contact_min_progress,
            late_contact_min_progress=self.schedule.late_contact_min_progress,
            liftoff_max_wait=self.schedule.liftoff_max_wait,
        )
