"""Whole-body impulse control (paper section 2.1, eq. 5; Kim et al. 2019): joint torques from
the full rigid-body dynamics (Pinocchio) around the MPC's ground reaction forces.

A drop-in replacement for control/leg_controller.py (same inputs, same motor command), plus
the body reference. Each tick:

1. Dynamics terms, once: M (crba), M^-1, h = C v + G (nonLinearEffects), the four feet's
   translational Jacobians J_F (LOCAL_WORLD_ALIGNED, foot centres) and J_F-dot v (classical
   acceleration at zero qddot). Pinocchio's free flyer is used as is: q = [p_WB, quaternion
   xyzw, joints], v = [v_WB in B, w_WB in B, joint rates] (joints mapped by name).
2. Kinematic task hierarchy with null-space projection (Kim et al. 2019):
   contact (stance feet: zero acceleration) > body orientation > body position (the point C
   fixed in B at p_BC = robot.p_BCom_nominal, the MPC's "COM") > swing feet (Bezier reference
   from the latched lift-off point to the foothold lowered by touchdown_depth,
   control/swing_trajectory.py).
   Task i's command is xddot_i = xddot_ref + Kp (x_ref - x) + Kd (xdot_ref - xdot) and
       qddot_i = qddot_i-1 + Jbar_i|pre (xddot_i - Jdot_i v - J_i qddot_i-1),
       Jbar = M^-1 J_pre^T (J_pre M^-1 J_pre^T)^-1  (dynamically consistent), J_pre = J N_i-1,
       N_i = N_i-1 (I - Jbar_i|pre J_i|pre),  qddot_0 = Jbar_c (-Jdot_c v),
   and the same recursion with kinematic pseudo-inverses (weight I) for the position step
   delta_q (errors) and the velocity qdot_cmd (reference velocities), which give the motors'
   joint targets q_des = q + delta_q (clipped to the joint limits), v_des = qdot_cmd. The
   inverses are damped (singularity-robust) near singular tasks, e.g. a straight knee.
3. The QP of eq. (5), over delta_a (6, the floating-base rows of qddot) and delta_f (3 per
   stance foot):
       min delta_a^T Q1 delta_a + delta_f^T Q2 delta_f
       s.t. S_f (M (qddot_cmd + [delta_a; 0]) + h) = S_f J_c^T (f_MPC + delta_f)
            |f_x| <= mu f_z, |f_y| <= mu f_z, fz_min <= f_z <= fz_max   (f = f_MPC + delta_f,
            world axes, the MPC's friction pyramid).
   The equality gives delta_a = b + A delta_f (M_ff is 6x6 and positive definite), which
   leaves a small QP in delta_f; its unconstrained minimum (one linear solve) is the answer
   whenever it satisfies the inequalities, else the QP is solved (clarabel). Any failure or
   non-finite result falls back to f = f_MPC, delta_a = 0 (counted).
4. tau = joint rows of (M qddot + h - J_c^T f), clamped to the model's torque limits
   (counted). Motor command: [q_des, v_des, kp, kd, tau_ff = tau] (control/motor_command.py),
   with the stance or swing joint gains.

Frames and orders: forces are ground reaction forces ON the robot in W, legs FR, FL, RR, RL;
joint vectors are in project order (FR, FL, RR, RL; hip, thigh, calf).
"""

import dataclasses
import math

import numpy as np
import pinocchio
import scipy.sparse
from scipy.linalg import lapack
from pydrake.systems.framework import LeafSystem

from quad_drake.common.rotations import (
    cross,
    rotation_from_quaternion,
    rotation_from_roll_pitch_yaw,
    skew,
)
from quad_drake.common.timing import timed
from quad_drake.control import motor_command
from quad_drake.control.friction_cone import (
    clip_into_cone,
    foot_constraint_rows,
    friction_rows,
    friction_violation,
)
from quad_drake.control.swing_trajectory import latch_liftoff, reach_down, swing_reference

BODY_REFERENCE_SIZE = 12
"""[roll, pitch, yaw, p_WC (3), w_WB in W (3), v_WC in W (3)] (planning/body_reference.py)."""

REACHING = 2.0
"""Swing start progress that marks a leg reaching down for a late contact."""

STATISTICS_SIZE = 3
"""[ticks, qp_failures_or_fallbacks, torque_saturation_count]."""

FEASIBILITY_TOLERANCE = 1e-9
"""[N] Slack allowed on the inequalities when accepting the closed-form minimum."""

PIVOT_RATIO = 1e-2
"""Cholesky pivots of a task's Gram matrix spread more than this trigger the eigenvalue
check for a near-singular task (normal A1 states: > 4e-2)."""

MAX_CONSTRAINT_CORRECTION = 1e-3
"""[N] A QP solution violating a constraint by more than this is treated as a failure
(smaller violations, the solvers' residuals, are projected away)."""

_LOCAL_WORLD_ALIGNED = pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclasses.dataclass
class WholeBodyControllerParams:
    """Parameters of the WBIC (YAML key controller.wbic).

    period [s]: control period.
    kp_body_orientation [1/s^2], kd_body_orientation [1/s]: body orientation task
        (acceleration units: wdot = Kp e_R + Kd (w_ref - w), e_R = log(R_ref R^T) in W).
    kp_body_position, kd_body_position: body (point C) position task, same units.
    kp_swing, kd_swing: swing foot position tasks (a = a_ref + Kp e + Kd edot).
    weight_delta_a: Q1, diagonal weight of delta_a; 6 values [linear x, y, z, angular x, y,
        z] of the base's acceleration in the base frame B (Pinocchio's free-flyer rows), or
        1 value for all six.
    weight_delta_f: Q2, diagonal weight of delta_f [1/N^2]; 3 values [fx, fy, fz] for every
        stance foot, or 1 value for all.
        The defaults (Q1 = 10, Q2 = 0.01) let the forces adapt so the body accelerates as
        the tasks command; MIT Cheetah's (0.1, 1) keep f ~ f_MPC and relax the base
        acceleration instead, which on the A1 (legs 56 % of the mass, the MPC's lumped
        model) left the swing feet 1 cm off their reference at touchdown and tracked pitch
        7x worse in the trot_flat scenario.
    friction_coefficient: mu of the friction cone |f_t| <= mu fz (world axes);
    fz_min, fz_max [N]: bounds on a stance foot's vertical force.
    kp_joint_swing [N m/rad], kd_joint_swing [N m s/rad]: motor PD of swing legs around the
        task hierarchy's joint targets; kp_joint_stance, kd_joint_stance: the same in stance.
    swing_height [m]: swing apex above the higher end point (as LegControllerParams).
    lift_fraction: the swing foot moves only vertically for this fraction of the swing at
        each end (control/swing_trajectory.py; for stairs).
    rise_fraction: the swing foot rises to its apex in this fraction of the swing (and comes
        down in the last one); 0.5 = MIT's curve, less = a plateau at the apex (stairs).
    reach_speed [m/s]: a leg reaching for a late contact (swing_progress 1: planned in
        stance, no contact sensed; gait_scheduler) moves its foot straight down at this speed,
        over the point where the reach began (following the foot instead let it drift off
        a tread it had almost reached).
    stub_distance [m]: the stumble reflex (0 = off). A swing foot that lags its reference
        horizontally by more than this before its descent has hit something it cannot see
        (a riser): its swing restarts from where it is (backed off by stub_backoff [m]) over
        the rest of the swing, rising first (stub_lift_fraction of the rest) to the apex
        above that point before moving on.
    touchdown_depth [m]: the swing reference ends this far below the foothold (MIT's
        Cheetah uses 3 mm), so a foot that tracks its reference closely is on the ground
        when its stance begins (a foot still in the air then, latched by the Kalman filter
        as planted, makes the height estimate drift: measured 2 cm/s at 0 here).
    pseudo_inverse_damping: the task pseudo-inverses invert J W J^T + lambda I with lambda
        this times the mean of its diagonal (a regulariser for exactly singular tasks).
    singularity_threshold: near-singular tasks (Gram eigenvalue ratio s_min / s_max below
        this) are damped, lambda rising smoothly from 0 at the threshold to threshold * s_max
        at a singularity (bounds the joint accelerations and steps near a straight knee).
    """

    period: float = 0.002
    kp_body_orientation: float = 100.0
    kd_body_orientation: float = 10.0
    kp_body_position: float = 100.0
    kd_body_position: float = 10.0
    kp_swing: float = 300.0
    kd_swing: float = 20.0
    weight_delta_a: list[float] = dataclasses.field(default_factory=lambda: [10.0] * 6)
    weight_delta_f: list[float] = dataclasses.field(default_factory=lambda: [0.01] * 3)
    friction_coefficient: float = 0.6
    fz_min: float = 0.0
    fz_max: float = 150.0
    kp_joint_swing: float = 20.0
    kd_joint_swing: float = 0.8
    kp_joint_stance: float = 3.0
    kd_joint_stance: float = 0.5
    swing_height: float = 0.08
    touchdown_depth: float = 0.005
    lift_fraction: float = 0.0
    rise_fraction: float = 0.5
    reach_speed: float = 0.3
    stub_distance: float = 0.0
    stub_lift_fraction: float = 0.4
    stub_backoff: float = 0.01
    pseudo_inverse_damping: float = 1e-8
    singularity_threshold: float = 1e-3

    def validate(self):
        prefix = "controller.whole_body."

        def finite(name):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{prefix}{name}: must be a finite number, got {value!r}")
            return value

        def numbers(name, size, names=""):
            # A list of `size` finite numbers, or 1 for all of them.
            try:
                values = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise ValueError(f"{prefix}{name}: must be a list of numbers") from None
            if values.size not in (1, size):
                raise ValueError(f"{prefix}{name}: must have {size} values{names} (or 1), "
                                 f"got {values.size}")
            if not np.all(np.isfinite(values)):
                raise ValueError(f"{prefix}{name}: must be finite")
            return values

        if not 0 < finite("period") <= 0.1:
            raise ValueError(f"{prefix}period: must be in (0, 0.1] s, got {self.period!r}")
        for name in ("kp_body_orientation", "kd_body_orientation", "kp_body_position",
                     "kd_body_position", "kp_swing", "kd_swing", "kp_joint_swing",
                     "kd_joint_swing", "kp_joint_stance", "kd_joint_stance",
                     "pseudo_inverse_damping", "singularity_threshold"):
            if finite(name) < 0:
                raise ValueError(f"{prefix}{name}: must be >= 0, got {getattr(self, name)!r}")
        for name, size in (("weight_delta_a", 6), ("weight_delta_f", 3)):
            weights = numbers(name, size)
            if np.any(weights <= 0):
                raise ValueError(f"{prefix}{name}: must be > 0 (the QP must be strictly "
                                 "convex)")
        if finite("friction_coefficient") <= 0:
            raise ValueError(f"{prefix}friction_coefficient: must be > 0, "
                             f"got {self.friction_coefficient!r}")
        if finite("fz_min") < 0:
            raise ValueError(f"{prefix}fz_min: must be >= 0 N, got {self.fz_min!r}")
        if finite("fz_max") <= self.fz_min:
            raise ValueError(f"{prefix}fz_max: must be > fz_min ({self.fz_min}), "
                             f"got {self.fz_max!r}")
        if finite("swing_height") <= 0:
            raise ValueError(f"{prefix}swing_height: must be > 0, got {self.swing_height!r}")
        if not 0 <= finite("lift_fraction") < 0.5:
            raise ValueError(f"{prefix}lift_fraction: must be in [0, 0.5), "
                             f"got {self.lift_fraction!r}")
        if not 0 < finite("rise_fraction") <= 0.5:
            raise ValueError(f"{prefix}rise_fraction: must be in (0, 0.5], "
                             f"got {self.rise_fraction!r}")
        if finite("stub_distance") < 0 or finite("stub_backoff") < 0:
            raise ValueError(f"{prefix}stub_distance, stub_backoff: must be >= 0")
        if not 0 <= finite("stub_lift_fraction") < 0.5:
            raise ValueError(f"{prefix}stub_lift_fraction: must be in [0, 0.5), "
                             f"got {self.stub_lift_fraction!r}")
        if finite("reach_speed") < 0:
            raise ValueError(f"{prefix}reach_speed: must be >= 0, got {self.reach_speed!r}")
        if not 0 <= finite("touchdown_depth") < self.swing_height:
            raise ValueError(f"{prefix}touchdown_depth: must be in [0, swing_height), "
                             f"got {self.touchdown_depth!r}")

    def q1(self) -> np.ndarray:
        """Q1's diagonal (6)."""
        return np.broadcast_to(np.asarray(self.weight_delta_a, dtype=float).reshape(-1),
                               (6,)).copy()

    def q2(self) -> np.ndarray:
        """Q2's diagonal per foot (3: fx, fy, fz)."""
        return np.broadcast_to(np.asarray(self.weight_delta_f, dtype=float).reshape(-1),
                               (3,)).copy()


@dataclasses.dataclass
class WholeBodyControllerSolution:
    """One tick's math (`WholeBodyController.calc_solution`). Pinocchio orders for the
    18-vectors (v: [v_WB in B, w_WB in B, joints in Pinocchio order]); project order (FR,
    FL, RR, RL; hip, thigh, calf) for the 12-vectors.

    status: "closed_form", "clarabel", "no_contact" (no stance foot: delta_a is
        fixed by the equality), "fallback: <why>" (f = f_MPC, delta_a = 0) or
        "hold: <why>" (nothing computed: non-finite input or result; the previous command
        is kept). ok: not a fallback and not a hold.
    stance: 4 bools. qddot_cmd, qddot (= qddot_cmd + [delta_a; 0]): 18.
    delta_q, qdot_cmd: 18, the kinematic hierarchy's position step and velocity.
    delta_a: 6 (Pinocchio's base rows). delta_f: 3 per stance foot (stance order).
    forces_W: 4x3 forces used (f_MPC + delta_f; zero for swing legs).
    tau_unclamped, tau: 12 joint torques before and after the torque limits.
    q_desired, v_desired: 12 joint targets. p_WF, p_ref: 4x3 feet and their references (a
    stance foot's reference is itself). liftoff: 4x3 latched lift-off points (or stub
    points, or where a reach for a late contact began); swing_start: 4 swing progresses at
    which they were latched (0 at lift-off, REACHING while reaching down), then the 4
    lift-off heights (the apex stays above them after a stub restart).
    q, v, M, h, J_feet (12 x 18), J_feet_dot_v (12): the dynamics terms (Pinocchio).
    """

    status: str
    stance: np.ndarray | None = None
    qddot_cmd: np.ndarray | None = None
    qddot: np.ndarray | None = None
    delta_q: np.ndarray | None = None
    qdot_cmd: np.ndarray | None = None
    delta_a: np.ndarray | None = None
    delta_f: np.ndarray | None = None
    forces_W: np.ndarray | None = None
    tau_unclamped: np.ndarray | None = None
    tau: np.ndarray | None = None
    q_desired: np.ndarray | None = None
    v_desired: np.ndarray | None = None
    p_WF: np.ndarray | None = None
    p_ref: np.ndarray | None = None
    liftoff: np.ndarray | None = None
    swing_start: np.ndarray | None = None
    q: np.ndarray | None = None
    v: np.ndarray | None = None
    M: np.ndarray | None = None
    h: np.ndarray | None = None
    J_feet: np.ndarray | None = None
    J_feet_dot_v: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return not self.status.startswith(("fallback", "hold"))

    @property
    def saturated(self) -> bool:
        return self.tau is not None and bool(np.any(self.tau != self.tau_unclamped))


class WholeBodyController(LeafSystem):
    """WBIC (paper eq. 5, Kim et al. 2019): joint torques and targets (see module docstring).

    .. pydrake_system::

        name: whole_body_controller
        input_ports:
        - base_state
        - joint_positions
        - joint_velocities
        - contact
        - swing_progress
        - swing_duration
        - footholds
        - foot_forces
        - body_reference
        - swing_heights (optional)
        - swing_lift_fractions (optional)
        - mass_scale (optional)
        output_ports:
        - motor_command
        - swing_reference
        - statistics

    Inputs (as LegController, plus body_reference), world frame W, legs FR, FL, RR, RL:
      base_state (13): [quaternion wxyz of R_WB, p_WB, w_WB in W, v_WB in W] (base origin).
      joint_positions, joint_velocities (12): project order.
      contact (4): 1 = stance. swing_progress (4) in [0, 1], swing_duration (4) [s].
      footholds (12): swing targets p_WF (foot centres).
      foot_forces (12): the MPC's ground reaction forces on the robot (f_MPC).
      body_reference (12): [roll, pitch, yaw, p_WC, w_WB in W, v_WC in W], C the point
          p_BC = robot.p_BCom_nominal of the base (the MPC's state layout).
      swing_heights (4) [m]: per leg, the apex above the higher end of its swing; <= 0 (or
          unconnected) = params.swing_height (the footstep planner gives less for a
          foothold whose height it knows).
      swing_lift_fractions (4): per leg, the swing's lift_fraction (the foot rises before
          it moves: the footstep planner asks for it where the map shows a riser just
          ahead of the lift-off); < 0 (or unconnected) = params.lift_fraction.
      mass_scale (1): the weighed mass relative to the model's (estimation/mass_estimator.py);
          M and h are scaled by it (unconnected: 1).
    Outputs (discrete state, updated every period and at initialization):
      motor_command (60): motor_command.pack(q_des, v_des, kp, kd, tau_ff).
      swing_reference (12): p_WF reference of every leg (a stance leg's is its foot).
      statistics (3): [ticks, qp_failures_or_fallbacks, torque_saturation_count]: updates
          run; updates that fell back to f_MPC or held the previous command; updates in which
          some joint torque was clamped.

    On a non-finite input (or result) the previous command is held and counted. The number
    of QP solves (ticks where the closed form was infeasible) is `qp_solve_count(context)`.
    """

    def __init__(self, *, robot, params: WholeBodyControllerParams):
        super().__init__()
        params.validate()
        self.set_name("whole_body_controller")
        self._robot = robot
        self._params = params
        model = robot.pinocchio_model
        self._model = model
        self._data = model.createData()  # scratch space, not state
        self._q_joints = robot.pinocchio_q_joints
        self._v_joints = robot.pinocchio_v_joints
        self._foot_frames = [model.getFrameId(name) for name in robot.foot_frame_names]
        if model.nv != 18 or sorted(self._v_joints.tolist()) != list(range(6, 18)):
            raise ValueError(f"{robot.name}: expected a free-flyer model with 12 joints")
        self._nv = model.nv
        q_nominal = robot.pinocchio_q(robot.nominal_joint_positions)
        M = pinocchio.crba(model, self._data, q_nominal)
        Minv = pinocchio.computeMinverse(model, self._data, q_nominal)
        self._symmetrize = not (np.allclose(M, M.T) and np.allclose(Minv, Minv.T))
        self._eye = np.eye(model.nv)
        self._zero_v = np.zeros(model.nv)
        self._p_BC = np.asarray(robot.p_BCom_nominal, dtype=float)
        self._minus_skew_p_BC = -skew(self._p_BC)
        self._zero3 = np.zeros(3)
        self._torque_limits = np.asarray(robot.torque_limits, dtype=float)
        self._joint_lower = np.asarray(robot.joint_lower_limits, dtype=float)
        self._joint_upper = np.asarray(robot.joint_upper_limits, dtype=float)
        self._q1 = params.q1()
        self._q2 = params.q2()
        self._q2_tiled = np.tile(self._q2, 4)
        self._damping = params.pseudo_inverse_damping
        # Constant rows a f <= 0 of the friction cone's approximation, per stance foot.
        self._cone_rows = friction_rows(params.friction_coefficient)
        self._qp_cache = {}  # per stance count: solver objects (scratch, data overwritten)
        self._index_cache = {}  # per contact pattern: index arrays (constant)
        self._bits = np.array([1, 2, 4, 8])

        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", 12)
        self.joint_velocities_input = self.DeclareVectorInputPort("joint_velocities", 12)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        self.swing_progress_input = self.DeclareVectorInputPort("swing_progress", 4)
        self.swing_duration_input = self.DeclareVectorInputPort("swing_duration", 4)
        self.footholds_input = self.DeclareVectorInputPort("footholds", 12)
        self.foot_forces_input = self.DeclareVectorInputPort("foot_forces", 12)
        self.body_reference_input = self.DeclareVectorInputPort(
            "body_reference", BODY_REFERENCE_SIZE)
        self.swing_heights_input = self.DeclareVectorInputPort("swing_heights", 4)
        self.swing_lift_fractions_input = self.DeclareVectorInputPort("swing_lift_fractions", 4)
        self.mass_scale_input = self.DeclareVectorInputPort("mass_scale", 1)

        # State: lift-off points (12), previous contact (4), command (60), reference (12),
        # statistics (3), QP solves (1).
        # Swing start per leg: 4x3 points, 4 progresses (0, or where a stub restarted it) and
        # 4 lift-off heights.
        self._liftoff = self.DeclareDiscreteState(20)
        self._previous_contact = self.DeclareDiscreteState(np.ones(4))
        self._command = self.DeclareDiscreteState(motor_command.MOTOR_COMMAND_SIZE)
        self._reference = self.DeclareDiscreteState(12)
        self._statistics = self.DeclareDiscreteState(STATISTICS_SIZE)
        self._qp_solves = self.DeclareDiscreteState(1)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_update)
        self.DeclarePeriodicDiscreteUpdateEvent(
            params.period, 0.0, timed("whole_body_controller")(self._calc_update))
        self.motor_command_output = self.DeclareStateOutputPort("motor_command", self._command)
        self.swing_reference_output = self.DeclareStateOutputPort(
            "swing_reference", self._reference)
        self.statistics_output = self.DeclareStateOutputPort("statistics", self._statistics)

        self._dynamics = timed("wbic_dynamics")(self._calc_dynamics)
        self._tasks = timed("wbic_tasks")(self._calc_task_hierarchy)
        self._qp = timed("wbic_qp")(self._calc_qp)

    # ----- public helpers ------------------------------------------------------------------

    def qp_solve_count(self, context) -> int:
        """Ticks whose closed-form minimum was infeasible, so the QP was solved."""
        return int(context.get_discrete_state(self._qp_solves).GetAtIndex(0))

    def calc_solution(self, context) -> WholeBodyControllerSolution:
        """Runs one tick's math on `context` (inputs and state) without changing it."""
        inputs = [port.Eval(context) for port in (
            self.base_state_input, self.joint_positions_input, self.joint_velocities_input,
            self.contact_input, self.swing_progress_input, self.swing_duration_input,
            self.footholds_input, self.foot_forces_input, self.body_reference_input)]
        if not math.isfinite(float(np.concatenate(inputs).sum())):
            return WholeBodyControllerSolution("hold: non-finite input")
        heights = (self.swing_heights_input.Eval(context)
                   if self.swing_heights_input.HasValue(context) else np.full(4, -1.0))
        swing_heights = np.where(np.asarray(heights) > 0, heights, self._params.swing_height)
        fractions = (self.swing_lift_fractions_input.Eval(context)
                     if self.swing_lift_fractions_input.HasValue(context) else np.full(4, -1.0))
        # (Bounded below 0.5: the horizontal motion needs some of the swing.)
        lift_fractions = np.where(np.asarray(fractions) >= 0,
                                  np.minimum(fractions, 0.45), self._params.lift_fraction)
        mass_scale = (float(self.mass_scale_input.Eval(context)[0])
                      if self.mass_scale_input.HasValue(context) else 1.0)
        if not (math.isfinite(mass_scale) and mass_scale > 0):
            return WholeBodyControllerSolution("hold: non-finite input")
        liftoff = context.get_discrete_state(self._liftoff).get_value()
        was_stance = context.get_discrete_state(self._previous_contact).get_value() > 0.5
        try:
            solution = self._calc_tick(*inputs, liftoff, was_stance, swing_heights,
                                       lift_fractions, mass_scale)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError) as error:
            return WholeBodyControllerSolution(f"hold: {type(error).__name__}: {error}")
        if not math.isfinite(float(np.concatenate(
                (solution.tau, solution.q_desired, solution.v_desired)).sum())):
            return WholeBodyControllerSolution("hold: non-finite result")
        return solution

    # ----- the tick ------------------------------------------------------------------------

    def _calc_update(self, context, state):
        solution = self.calc_solution(context)
        statistics = context.get_discrete_state(self._statistics).get_value().copy()
        statistics[0] += 1
        if not solution.ok:
            statistics[1] += 1
        if solution.status.startswith(("clarabel", "fallback: clarabel")):
            state.get_mutable_vector(self._qp_solves).SetAtIndex(
                0, self.qp_solve_count(context) + 1)
        if solution.tau is not None:
            if solution.saturated:
                statistics[2] += 1
            params = self._params
            stance_joints = np.repeat(solution.stance, 3)
            kp = np.where(stance_joints, params.kp_joint_stance, params.kp_joint_swing)
            kd = np.where(stance_joints, params.kd_joint_stance, params.kd_joint_swing)
            state.get_mutable_vector(self._command).SetFromVector(motor_command.pack(
                solution.q_desired, solution.v_desired, kp, kd, solution.tau))
            state.get_mutable_vector(self._reference).SetFromVector(solution.p_ref.reshape(12))
            state.get_mutable_vector(self._liftoff).SetFromVector(np.concatenate(
                [solution.liftoff.reshape(12), solution.swing_start]))
            state.get_mutable_vector(self._previous_contact).SetFromVector(
                solution.stance.astype(float))
        # (On a hold the command, reference, lift-off points and contact keep their values.)
        state.get_mutable_vector(self._statistics).SetFromVector(statistics)

    def _calc_tick(self, base, joint_positions, joint_velocities, contact, progress,
                   duration, footholds, forces_mpc, body_reference, liftoff_previous,
                   was_stance, swing_heights=None,
                   lift_fractions=None, mass_scale=1.0) -> WholeBodyControllerSolution:
        params = self._params
        nv = self._nv
        norm = math.sqrt(float(base[0:4] @ base[0:4]))
        if not norm > 1e-9:
            raise ValueError("zero quaternion")
        qw, qx, qy, qz = (base[0:4] / norm).tolist()
        R_WB = rotation_from_quaternion(base[0:4])
        p_WB, w_W, v_W = base[4:7], base[7:10], base[10:13]
        q = np.empty(self._model.nq)
        q[0:3] = p_WB
        q[3:7] = (qx, qy, qz, qw)
        q[self._q_joints] = joint_positions
        v = np.empty(nv)
        v[0:3] = v_W @ R_WB          # R_WB^T v_W
        v[3:6] = w_W @ R_WB
        v[self._v_joints] = joint_velocities

        M, Minv, h, J_feet, J_feet_dot_v, p_WF = self._dynamics(q, v)
        if mass_scale != 1.0:
            # Every link's mass and inertia scaled: M and h (C v + g) scale with them.
            M, Minv, h = M * mass_scale, Minv / mass_scale, h * mass_scale
        v_WF = J_feet @ v

        # Contact and swing references (lift-off points latched as in LegController).
        stance = contact > 0.5
        _, swing_legs, stance_rows, swing_rows = self._contact_indices(stance)
        # A swing also starts afresh after a reach: a foot that unloads a tick before its
        # scheduled lift-off reaches down for that tick, and its next swing must not keep
        # the reach's start (REACHING put the reference at the swing's end, the foothold
        # on the ground, from the first tick: the foot dragged along the tread until the
        # stumble reflex restarted the swing from where it was).
        was_reaching = (liftoff_previous[12:16] >= REACHING) & (progress < 1.0)
        restart = stance | was_stance | was_reaching
        liftoff = latch_liftoff(liftoff_previous[:12].reshape(4, 3), p_WF, stance,
                                was_stance | was_reaching)
        swing_start = np.where(restart, 0.0, liftoff_previous[12:16])
        # The lift-off height survives a stub restart: the apex stays above it.
        liftoff_z = np.where(restart, p_WF[:, 2], liftoff_previous[16:20])
        p_ref = p_WF.copy()

        # Body tasks: orientation (w_WB = R_WB w_B: J = [0, R, 0], Jdot v = 0) and the point
        # C (p_WC = p_WB + R p_BC: J = [R, -R [p_BC]x, 0], Jdot v = w x v_WC).
        r_W = R_WB @ self._p_BC
        p_WC = p_WB + r_W
        v_WC = v_W + cross(w_W, r_W)
        R_ref = rotation_from_roll_pitch_yaw(*body_reference[0:3].tolist())
        orientation_error = pinocchio.log3(R_ref @ R_WB.T)
        J_orientation = np.zeros((3, nv))
        J_orientation[:, 3:6] = R_WB
        J_position = np.zeros((3, nv))
        J_position[:, 0:3] = R_WB
        J_position[:, 3:6] = R_WB @ self._minus_skew_p_BC
        position_error = body_reference[3:6] - p_WC
        targets = np.empty((3, 2))
        targets[:, 0] = orientation_error
        targets[:, 1] = body_reference[6:9]
        tasks = [(J_orientation, self._zero3,
                  params.kp_body_orientation * orientation_error
                  + params.kd_body_orientation * (body_reference[6:9] - w_W), targets)]
        targets = np.empty((3, 2))
        targets[:, 0] = position_error
        targets[:, 1] = body_reference[9:12]
        tasks.append((J_position, cross(w_W, v_WC),
                      params.kp_body_position * position_error
                      + params.kd_body_position * (body_reference[9:12] - v_WC), targets))
        if swing_legs.size:
            targets_W = footholds.reshape(4, 3)[swing_legs]
            targets_W[:, 2] -= params.touchdown_depth
            start = swing_start[swing_legs]
            s_swing = progress[swing_legs]
            restarted = start > 0.0
            apex = np.maximum(liftoff_z[swing_legs], targets_W[:, 2]) + (
                params.swing_height if swing_heights is None else swing_heights[swing_legs])
            height = np.maximum(
                apex - np.maximum(liftoff[swing_legs, 2], targets_W[:, 2]), 0.0)
            p_swing, v_swing, a_swing = swing_reference(
                liftoff[swing_legs], targets_W, height,
                np.clip((s_swing - start) / (1.0 - start), 0.0, 1.0),
                np.maximum(duration[swing_legs] * (1.0 - start), 1e-3),
                lift_fraction=np.where(restarted, params.stub_lift_fraction,
                                       params.lift_fraction if lift_fractions is None
                                       else lift_fractions[swing_legs]),
                rise_fraction=params.rise_fraction)
            if params.stub_distance > 0:
                lag = p_swing[:, :2] - p_WF[swing_legs, :2]
                distance = np.sqrt(np.sum(lag**2, axis=1))
                direction = lag / np.maximum(distance, 1e-9)[:, None]
                speed = np.sum(v_WF[swing_rows].reshape(-1, 3)[:, :2] * direction, axis=1)
                # Blocked: far behind its reference, not moving towards it, below the apex.
                stubbed = ((distance > params.stub_distance) & (speed < 0.1)
                           & (p_WF[swing_legs, 2] < apex - 0.02)
                           & (s_swing < 1.0 - params.rise_fraction))
                if stubbed.any():
                    legs = swing_legs[stubbed]
                    back = lag[stubbed] / distance[stubbed, None] * params.stub_backoff
                    liftoff[legs] = p_WF[legs]
                    liftoff[legs, :2] -= back
                    swing_start[legs] = s_swing[stubbed]
            reaching = progress[swing_legs] >= 1.0
            if reaching.any():
                # The reach holds the xy where it began (latched as the leg's swing start,
                # marked by a start progress of REACHING).
                legs = swing_legs[reaching]
                began = legs[swing_start[legs] < REACHING]
                liftoff[began] = p_WF[began]
                swing_start[began] = REACHING
                p_reach, v_reach, a_reach = reach_down(p_WF[legs], params.reach_speed,
                                                       hold_xy=liftoff[legs, :2])
                p_swing[reaching], v_swing[reaching], a_swing[reaching] = (
                    p_reach, v_reach, a_reach)
            p_ref[swing_legs] = p_swing
            swing_error = (p_swing - p_WF[swing_legs]).reshape(-1)
            v_swing = v_swing.reshape(-1)
            swing_acceleration = (a_swing.reshape(-1) + params.kp_swing * swing_error
                                  + params.kd_swing * (v_swing - v_WF[swing_rows]))

            targets = np.empty((swing_error.size, 2))
            targets[:, 0] = swing_error
            targets[:, 1] = v_swing
            tasks.append((J_feet[swing_rows], J_feet_dot_v[swing_rows], swing_acceleration,
                          targets))
        J_c = J_feet[stance_rows]
        qddot_cmd, delta_q, qdot_cmd = self._tasks(
            Minv, J_c, J_feet_dot_v[stance_rows], tasks)

        # The QP of eq. (5).
        f_mpc = forces_mpc[stance_rows]
        delta_a, delta_f, status = self._qp(M, h, qddot_cmd, J_c, f_mpc)
        f_stance = f_mpc + delta_f
        qddot = qddot_cmd.copy()
        qddot[0:6] += delta_a
        generalized = M @ qddot + h - J_c.T @ f_stance
        tau_unclamped = generalized[self._v_joints]
        tau = np.minimum(np.maximum(tau_unclamped, -self._torque_limits), self._torque_limits)

        forces_W = np.zeros(12)
        forces_W[stance_rows] = f_stance
        q_desired = np.minimum(np.maximum(joint_positions + delta_q[self._v_joints],
                                          self._joint_lower), self._joint_upper)
        return WholeBodyControllerSolution(
            status=status, stance=stance, qddot_cmd=qddot_cmd, qddot=qddot, delta_q=delta_q,
            qdot_cmd=qdot_cmd,
            delta_a=delta_a, delta_f=delta_f, forces_W=forces_W.reshape(4, 3),
            tau_unclamped=tau_unclamped, tau=tau, q_desired=q_desired,
            v_desired=qdot_cmd[self._v_joints], p_WF=p_WF, p_ref=p_ref, liftoff=liftoff,
            swing_start=np.concatenate([swing_start, liftoff_z]),
            q=q, v=v, M=M, h=h, J_feet=J_feet, J_feet_dot_v=J_feet_dot_v)

    def _contact_indices(self, stance):
        """(stance legs, swing legs, stance rows, swing rows) as index arrays (rows: of the
        12 feet coordinates), cached per contact pattern."""
        key = int(stance @ self._bits)
        if key not in self._index_cache:
            rows = np.repeat(stance, 3)
            self._index_cache[key] = (np.flatnonzero(stance), np.flatnonzero(~stance),
                                      np.flatnonzero(rows), np.flatnonzero(~rows))
        return self._index_cache[key]

    # ----- 1. dynamics terms ---------------------------------------------------------------

    def _calc_dynamics(self, q, v):
        """M, M^-1, h, J_feet (12 x 18, LOCAL_WORLD_ALIGNED translational), J_feet-dot v
        (12) and p_WF (4x3), from Pinocchio (one pass each)."""
        model, data = self._model, self._data
        M = pinocchio.crba(model, data, q).copy()
        Minv = pinocchio.computeMinverse(model, data, q).copy()
        if self._symmetrize:  # Pinocchio versions that fill only the upper triangles
            M = np.triu(M) + np.triu(M, 1).T
            Minv = np.triu(Minv) + np.triu(Minv, 1).T
        h = pinocchio.nonLinearEffects(model, data, q, v).copy()
        pinocchio.forwardKinematics(model, data, q, v, self._zero_v)
        pinocchio.computeJointJacobians(model, data)
        pinocchio.updateFramePlacements(model, data)
        J_feet = np.empty((12, self._nv))
        J_feet_dot_v = np.empty(12)
        p_WF = np.empty((4, 3))
        for leg, frame in enumerate(self._foot_frames):
            J_feet[3 * leg:3 * leg + 3] = pinocchio.getFrameJacobian(
                model, data, frame, _LOCAL_WORLD_ALIGNED)[0:3]
            J_feet_dot_v[3 * leg:3 * leg + 3] = pinocchio.getFrameClassicalAcceleration(
                model, data, frame, _LOCAL_WORLD_ALIGNED).linear
            p_WF[leg] = data.oMf[frame].translation
        return M, Minv, h, J_feet, J_feet_dot_v, p_WF

    # ----- 2. task hierarchy ---------------------------------------------------------------

    def _inverse_transposes(self, J_pre, weights):
        """X (2 x k x 18) with X[i]^T = W_i J_i^T (J_i W_i J_i^T + lambda_i I)^-1, for the
        pair J_pre (2 x k x 18) and weights (2 x 18 x 18: M^-1, I): the dynamically
        consistent and the kinematic damped pseudo-inverses, transposed."""
        JW = J_pre @ weights
        gram = JW @ J_pre.transpose(0, 2, 1)
        k = gram.shape[1]
        diagonal = gram.reshape(2, k * k)[:, ::k + 1]
        diagonal += (self._damping / k) * diagonal.sum(axis=1, keepdims=True) + 1e-14
        X = np.empty_like(JW)
        for i in range(2):
            factor, X[i], info = lapack.dposv(gram[i], JW[i])
            # Cholesky pivots (diag^2) spread by more than PIVOT_RATIO: maybe near-singular.
            pivots = factor.diagonal()
            if info != 0 or pivots.min() ** 2 < PIVOT_RATIO * pivots.max() ** 2:
                X[i] = self._filtered_inverse_transpose(gram[i], JW[i])
        return X

    def _filtered_inverse_transpose(self, gram, JW):
        """The same in the eigenbasis of gram, with singularity-robust damping: eigenvalues
        below singularity_threshold times the largest get damped, up to lambda =
        singularity_threshold * s_max as the smallest tends to zero (continuous with the
        undamped inverse at the threshold; bounded gains near singular configurations)."""
        eigenvalues, vectors = np.linalg.eigh(gram)
        eigenvalues = np.maximum(eigenvalues, 0.0)
        largest = max(float(eigenvalues[-1]), 1e-300)
        threshold = self._params.singularity_threshold
        damping = (threshold * largest
                   * max(0.0, 1.0 - float(eigenvalues[0]) / (threshold * largest)))
        inverse = 1.0 / (eigenvalues + damping + 1e-300)
        return (vectors * inverse) @ (vectors.T @ JW)

    def _calc_task_hierarchy(self, Minv, J_c, J_c_dot_v, tasks):
        """(qddot_cmd, delta_q, qdot_cmd), 18 each, of the prioritised tasks (module
        docstring, step 2). tasks: (J, Jdot v, xddot command, [position error, reference
        velocity] as a k x 2 array) in priority order, after the contact constraint.

        The dynamically consistent recursion (weight M^-1) and the kinematic one (weight I)
        run side by side as the two layers of stacked arrays: projectors N (2 x 18 x 18) and
        solutions S (2 x 18 x 2), S[0] = [qddot, 0], S[1] = [delta_q, qdot]."""
        nv = self._nv
        weights = np.empty((2, nv, nv))
        weights[0] = Minv
        weights[1] = self._eye
        S = np.zeros((2, nv, 2))
        if J_c.shape[0]:
            X = self._inverse_transposes(np.broadcast_to(J_c, (2,) + J_c.shape), weights)
            S[0, :, 0] = X[0].T @ -J_c_dot_v
            N = self._eye - X.transpose(0, 2, 1) @ J_c
        else:
            N = np.broadcast_to(self._eye, (2, nv, nv))
        last = len(tasks) - 1
        for index, (J, J_dot_v, xddot, targets) in enumerate(tasks):
            J_pre = J @ N
            X = self._inverse_transposes(J_pre, weights)
            goal = np.zeros((2, J.shape[0], 2))
            goal[0, :, 0] = xddot - J_dot_v
            goal[1] = targets
            S = S + X.transpose(0, 2, 1) @ (goal - J @ S)
            if index < last:
                N = N - (N @ X.transpose(0, 2, 1)) @ J_pre
        return S[0, :, 0], S[1, :, 0], S[1, :, 1]

    # ----- 3. the QP of eq. (5) ------------------------------------------------------------

    def _calc_qp(self, M, h, qddot_cmd, J_c, f_mpc):
        """(delta_a, delta_f, status). delta_a = b + A delta_f from the floating-base rows;
        delta_f from the closed form or the QP (module docstring, step 3)."""
        base_rows = M[0:6] @ qddot_cmd + h[0:6]
        M_ff = M[0:6, 0:6]
        n = J_c.shape[0]
        if n == 0:
            _, delta_a, info = lapack.dposv(M_ff, -base_rows)
            if info != 0:
                return np.zeros(6), np.zeros(0), "fallback: M_ff not positive definite"
            return delta_a, np.zeros(0), "no_contact"
        J_cf_T = J_c[:, 0:6].T
        rhs = np.empty((6, n + 1))
        rhs[:, 0] = J_cf_T @ f_mpc - base_rows
        rhs[:, 1:] = J_cf_T
        _, solution, info = lapack.dposv(M_ff, rhs)
        if info != 0:
            return np.zeros(6), np.zeros(n), "fallback: M_ff not positive definite"
        b, A = solution[:, 0], solution[:, 1:]
        Q1A = self._q1[:, None] * A
        hessian = A.T @ Q1A
        hessian.flat[::n + 1] += self._q2_tiled[:n]
        gradient = Q1A.T @ b
        status = "closed_form"
        _, delta_f, info = lapack.dposv(hessian, -gradient)
        if info != 0 or not self._feasible(f_mpc + delta_f, FEASIBILITY_TOLERANCE):
            status = "clarabel"
            # Same minimiser, Hessian diagonal ~ 1: the solvers' tolerances are relative to
            # the cost's scale, which the weights otherwise set (1e-8 gaps ~ 1e-3 N).
            scale = n / float(hessian.trace())
            delta_f, why = self._solve_clarabel(hessian * scale, gradient * scale, f_mpc)
            if delta_f is None or not np.all(np.isfinite(delta_f)):
                return np.zeros(6), np.zeros(n), f"fallback: {status}: {why}"
            projected = self._project(f_mpc + delta_f)
            correction = float(np.max(np.abs(projected - f_mpc - delta_f)))
            if correction > MAX_CONSTRAINT_CORRECTION:
                return (np.zeros(6), np.zeros(n),
                        f"fallback: {status}: constraints violated by {correction:.3g} N")
            delta_f = projected - f_mpc
        return b + A @ delta_f, delta_f, status

    def _feasible(self, forces, tolerance) -> bool:
        f = forces.reshape(-1, 3)
        fz = f[:, 2]
        params = self._params
        tangential = friction_violation(f, self._cone_rows)
        return bool(fz.min() >= params.fz_min - tolerance
                    and fz.max() <= params.fz_max + tolerance
                    and tangential.max() <= tolerance)

    def _project(self, forces) -> np.ndarray:
        """Clips fz into its bounds, then fx, fy into the cone's approximation (removes
        residuals)."""
        f = forces.reshape(-1, 3).copy()
        f[:, 2] = np.clip(f[:, 2], self._params.fz_min, self._params.fz_max)
        return clip_into_cone(f, self._cone_rows).reshape(-1)

    def _constraint_rows(self, n):
        """G, g0 with G f <= g0 for n / 3 stance feet: per foot the friction cone's rows,
        fz <= fz_max and -fz <= -fz_min."""
        foot, bounds = foot_constraint_rows(self._cone_rows, self._params.fz_min,
                                            self._params.fz_max)
        G = scipy.sparse.kron(scipy.sparse.identity(n // 3), foot, format="csc")
        g0 = np.tile(bounds, n // 3)
        return G, g0

    def _solve_clarabel(self, hessian, gradient, f_mpc):
        """The delta_f QP, min 0.5 x^T H x + g^T x s.t. G (f_MPC + x) <= g0, through the
        clarabel package; one solver per stance count, its data overwritten each solve."""
        import clarabel

        n = hessian.shape[0]
        key = ("clarabel", n)
        if key not in self._qp_cache:
            G, g0 = self._constraint_rows(n)
            columns, rows = np.triu_indices(n)[1], np.triu_indices(n)[0]
            order = np.lexsort((rows, columns))        # column-major upper triangle
            rows, columns = rows[order], columns[order]
            column_starts = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            settings.presolve_enable = False
            settings.input_sparse_dropzeros = False
            settings.tol_gap_abs = settings.tol_gap_rel = 1e-10  # ~1e-6 N (default ~1e-4)
            P = scipy.sparse.csc_matrix((hessian[rows, columns], rows, column_starts),
                                        shape=(n, n))
            solver = clarabel.DefaultSolver(P, gradient, G, g0 - G @ f_mpc,
                                            [clarabel.NonnegativeConeT(G.shape[0])], settings)
            self._qp_cache[key] = (solver, G, g0, rows, columns)
        else:
            solver, G, g0, rows, columns = self._qp_cache[key]
            solver.update(P=hessian[rows, columns], q=gradient, b=g0 - G @ f_mpc)
        result = solver.solve()
        if result.status not in (clarabel.SolverStatus.Solved,
                                 clarabel.SolverStatus.AlmostSolved):
            return None, str(result.status)
        return np.asarray(result.x), str(result.status)
