"""Whole-body impulse control (paper section 2.1, eq. 5; Kim et al. 2019): joint torques from
the full rigid-body dynamics (Pinocchio) around the MPC's ground reaction forces.

Each tick, from the parts in control/wbic/:
1. Dynamics terms (wbic/dynamics.py): M, M^-1, h = C v + g, the feet's Jacobians and J-dot v.
2. Tasks (wbic/tasks.py) in priority order: contact (stance feet: zero acceleration) > body
   orientation > body position (the point C fixed in B at p_BC = robot.p_BCom_nominal, the
   MPC's "COM") > swing feet (the swing controller's references, control/swing_controller.py).
3. The kinematic null-space recursion (wbic/hierarchy.py): qddot_cmd, and the joint targets
   q_des = q + delta_q (clipped to the joint limits), v_des = qdot_cmd.
4. The QP of eq. (5) (wbic/qp.py): the floating-base and force relaxations delta_a, delta_f.
5. tau = joint rows of (M qddot + h - J_c^T f), clamped to the model's torque limits.
   Motor command: [q_des, v_des, kp, kd, tau_ff = tau] (control/motor_command.py), with the
   stance or swing joint gains.

Frames and orders: forces are ground reaction forces ON the robot in W, legs FR, FL, RR, RL;
joint vectors are in project order (FR, FL, RR, RL; hip, thigh, calf).
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.time_windows import within
from quad_drake.common.timing import timed
from quad_drake.control import motor_command
from quad_drake.control.contact_force_limits import ContactForceLimits
from quad_drake.control.wbic.dynamics import RobotDynamics
from quad_drake.control.wbic.hierarchy import prioritized_commands
from quad_drake.control.wbic.qp import ReactionForceQp
from quad_drake.control.wbic.tasks import body_orientation_task, body_position_task, foot_task
from quad_drake.robot.model import Robot

BODY_REFERENCE_SIZE = 12
"""[roll, pitch, yaw, p_WC (3), w_WB in W (3), v_WC in W (3)] (planning/body_reference.py)."""

STATISTICS_SIZE = 3
"""[ticks, qp_failures_or_fallbacks, torque_saturation_count]."""


@dataclasses.dataclass
class WholeBodyControllerParams:
    """Gains and weights of the WBIC (YAML key controller.whole_body).

    kp_body_orientation [1/s^2], kd_body_orientation [1/s]: the orientation task
        (wdot = Kp e_R + Kd (w_ref - w)); kp_body_position, kd_body_position: the point C's.
    kp_swing [1/s^2], kd_swing [1/s]: the swing feet's tasks (a = a_ref + Kp e + Kd edot).
    weight_delta_a: Q1, the diagonal weight of delta_a: 6 values [linear x, y, z, angular x,
        y, z] (the base frame B, Pinocchio's free-flyer rows), or 1 for all six.
    weight_delta_f [1/N^2]: Q2, the diagonal weight of delta_f: 3 values [fx, fy, fz] for
        every stance foot, or 1 for all. (Q1 = 10, Q2 = 0.01 let the forces adapt to the
        tasks; MIT Cheetah's (0.1, 1) tracked pitch 7x worse on the A1: docs/results.md.)
    kp_joint_swing [N m/rad], kd_joint_swing [N m s/rad]: motor PD of swing legs around the
        hierarchy's joint targets; kp_joint_stance, kd_joint_stance: the same in stance.
    """

    kp_body_orientation: float = parameter(100.0, minimum=0.0, unit="1/s^2")
    kd_body_orientation: float = parameter(10.0, minimum=0.0, unit="1/s")
    kp_body_position: float = parameter(100.0, minimum=0.0, unit="1/s^2")
    kd_body_position: float = parameter(10.0, minimum=0.0, unit="1/s")
    kp_swing: float = parameter(300.0, minimum=0.0, unit="1/s^2")
    kd_swing: float = parameter(20.0, minimum=0.0, unit="1/s")
    weight_delta_a: list[float] = parameter(default_factory=lambda: [10.0] * 6, greater_than=0.0)
    weight_delta_f: list[float] = parameter(
        default_factory=lambda: [0.01] * 3, greater_than=0.0, unit="1/N^2"
    )
    kp_joint_swing: float = parameter(20.0, minimum=0.0, unit="N m/rad")
    kd_joint_swing: float = parameter(0.8, minimum=0.0, unit="N m s/rad")
    kp_joint_stance: float = parameter(3.0, minimum=0.0, unit="N m/rad")
    kd_joint_stance: float = parameter(0.5, minimum=0.0, unit="N m s/rad")

    def validate(self, prefix: str = "controller.whole_body."):
        validate_fields(self, prefix)
        for name, size in (("weight_delta_a", 6), ("weight_delta_f", 3)):
            if len(getattr(self, name)) not in (1, size):
                raise ValueError(
                    f"{prefix}{name}: must have {size} values (or 1), "
                    f"got {len(getattr(self, name))}"
                )

    def q1(self) -> np.ndarray:
        """Q1's diagonal (6)."""
        return np.broadcast_to(np.asarray(self.weight_delta_a, dtype=float), (6,)).copy()

    def q2(self) -> np.ndarray:
        """Q2's diagonal per foot (3: fx, fy, fz)."""
        return np.broadcast_to(np.asarray(self.weight_delta_f, dtype=float), (3,)).copy()


@dataclasses.dataclass
class WholeBodyControllerSolution:
    """One tick's math (`WholeBodyController.calc_solution`). Pinocchio orders for the
    18-vectors (v: [v_WB in B, w_WB in B, joints in Pinocchio order]); project order (FR,
    FL, RR, RL; hip, thigh, calf) for the 12-vectors.

    status: "closed_form", "clarabel", "no_contact" (no stance foot: delta_a is fixed by the
        equality), "fallback: <why>" (f = f_MPC, delta_a = 0) or "hold: <why>" (nothing
        computed: non-finite input or result; the previous command is kept). ok: not a
        fallback and not a hold.
    stance: 4 bools. qddot_cmd, qddot (= qddot_cmd + [delta_a; 0]): 18.
    delta_q, qdot_cmd: 18, the kinematic hierarchy's position step and velocity.
    delta_a: 6 (Pinocchio's base rows). delta_f: 3 per stance foot (stance order).
    forces_W: 4x3 forces used (f_MPC + delta_f; zero for swing legs).
    tau_unclamped, tau: 12 joint torques before and after the torque limits.
    q_desired, v_desired: 12 joint targets. p_WF, p_ref: 4x3 feet and their references.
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
    """WBIC (paper eq. 5, Kim et al. 2019): joint torques and targets (module docstring).

    .. pydrake_system::

        name: whole_body_controller
        input_ports:
        - base_state
        - joint_positions
        - joint_velocities
        - contact
        - foot_references
        - foot_forces
        - body_reference
        - mass_scale (optional)
        output_ports:
        - motor_command
        - statistics

    Inputs (world frame W, legs FR, FL, RR, RL):
      base_state (13): [quaternion wxyz of R_WB, p_WB, w_WB in W, v_WB in W] (base origin).
      joint_positions, joint_velocities (12): project order. contact (4): 1 = stance.
      foot_references (36): [p_ref, v_ref, a_ref] of the feet (control/swing_controller.py).
      foot_forces (12): the MPC's ground reaction forces on the robot (f_MPC).
      body_reference (12): [roll, pitch, yaw, p_WC, w_WB in W, v_WC in W], C the point
          p_BC = robot.p_BCom_nominal of the base (the MPC's state layout).
      mass_scale (1): the weighed mass relative to the model's (estimation/mass_estimator.py);
          M and h are scaled by it (unconnected: 1).
    Outputs (discrete state, updated every period and at initialization):
      motor_command (60): motor_command.pack(q_des, v_des, kp, kd, tau_ff).
      statistics (3): [ticks, qp_failures_or_fallbacks, torque_saturation_count].

    On a non-finite input (or result) the previous command is held and counted. The number
    of QP solves (ticks where the closed form was infeasible) is `qp_solve_count(context)`.
    """

    def __init__(
        self,
        *,
        robot: Robot,
        params: WholeBodyControllerParams,
        force_limits: ContactForceLimits,
        period: float = CONTROL_PERIOD,
        failures=(),
    ):
        """failures: (start [s], end [s]) windows in which the QP reports failure (an
        injected fault: the fallback f = f_MPC, delta_a = 0 runs)."""
        super().__init__()
        params.validate()
        force_limits.validate()
        self.set_name("whole_body_controller")
        self._params = params
        self._failures = list(failures)
        self._dynamics = RobotDynamics(robot)
        self._qp = ReactionForceQp(force_limits=force_limits, q1=params.q1(), q2=params.q2())
        self._p_BC = np.asarray(robot.p_BCom_nominal, dtype=float)
        self._torque_limits = np.asarray(robot.torque_limits, dtype=float)
        self._joint_lower = np.asarray(robot.joint_lower_limits, dtype=float)
        self._joint_upper = np.asarray(robot.joint_upper_limits, dtype=float)

        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", 12)
        self.joint_velocities_input = self.DeclareVectorInputPort("joint_velocities", 12)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        self.foot_references_input = self.DeclareVectorInputPort("foot_references", 36)
        self.foot_forces_input = self.DeclareVectorInputPort("foot_forces", 12)
        self.body_reference_input = self.DeclareVectorInputPort(
            "body_reference", BODY_REFERENCE_SIZE
        )
        self.mass_scale_input = self.DeclareVectorInputPort("mass_scale", 1)

        self._command = self.DeclareDiscreteState(motor_command.MOTOR_COMMAND_SIZE)
        self._statistics = self.DeclareDiscreteState(STATISTICS_SIZE)
        self._qp_solves = self.DeclareDiscreteState(1)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_update)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period, 0.0, timed("whole_body_controller")(self._calc_update)
        )
        self.motor_command_output = self.DeclareStateOutputPort("motor_command", self._command)
        self.statistics_output = self.DeclareStateOutputPort("statistics", self._statistics)

        self._terms = timed("wbic_dynamics")(self._dynamics.terms)
        self._hierarchy = timed("wbic_tasks")(prioritized_commands)
        self._solve_qp = timed("wbic_qp")(self._qp.solve)

    def qp_solve_count(self, context) -> int:
        """Ticks whose closed-form minimum was infeasible, so the QP was solved."""
        return int(context.get_discrete_state(self._qp_solves).GetAtIndex(0))

    def calc_solution(self, context) -> WholeBodyControllerSolution:
        """Runs one tick's math on `context` (inputs and state) without changing it."""
        inputs = [
            port.Eval(context)
            for port in (
                self.base_state_input,
                self.joint_positions_input,
                self.joint_velocities_input,
                self.contact_input,
                self.foot_references_input,
                self.foot_forces_input,
                self.body_reference_input,
            )
        ]
        mass_scale = (
            float(self.mass_scale_input.Eval(context)[0])
            if self.mass_scale_input.HasValue(context)
            else 1.0
        )
        if not (
            math.isfinite(float(np.concatenate(inputs).sum()))
            and math.isfinite(mass_scale)
            and mass_scale > 0
        ):
            return WholeBodyControllerSolution("hold: non-finite input")
        try:
            solution = self._calc_tick(
                *inputs, mass_scale, qp_fails=within(self._failures, context.get_time())
            )
        except (ValueError, np.linalg.LinAlgError, FloatingPointError) as error:
            return WholeBodyControllerSolution(f"hold: {type(error).__name__}: {error}")
        if not math.isfinite(
            float(np.concatenate((solution.tau, solution.q_desired, solution.v_desired)).sum())
        ):
            return WholeBodyControllerSolution("hold: non-finite result")
        return solution

    def _calc_update(self, context, state):
        solution = self.calc_solution(context)
        statistics = context.get_discrete_state(self._statistics).get_value().copy()
        statistics[0] += 1
        if not solution.ok:
            statistics[1] += 1
        if solution.status.startswith(("clarabel", "fallback: clarabel")):
            state.get_mutable_vector(self._qp_solves).SetAtIndex(
                0, self.qp_solve_count(context) + 1
            )
        if solution.tau is not None:  # (on a hold the command keeps its value)
            if solution.saturated:
                statistics[2] += 1
            params = self._params
            stance_joints = np.repeat(solution.stance, 3)
            kp = np.where(stance_joints, params.kp_joint_stance, params.kp_joint_swing)
            kd = np.where(stance_joints, params.kd_joint_stance, params.kd_joint_swing)
            state.get_mutable_vector(self._command).SetFromVector(
                motor_command.pack(solution.q_desired, solution.v_desired, kp, kd, solution.tau)
            )
        state.get_mutable_vector(self._statistics).SetFromVector(statistics)

    def _tasks(self, robot_state, terms, stance, references, body_reference):
        """The tasks below the contact constraint, in priority order (module docstring)."""
        params, nv = self._params, self._dynamics.nv
        R_WB, w_W = robot_state.R_WB, robot_state.w_W
        tasks = [
            body_orientation_task(
                R_WB=R_WB,
                w_W=w_W,
                rpy_ref=body_reference[0:3],
                w_ref=body_reference[6:9],
                kp=params.kp_body_orientation,
                kd=params.kd_body_orientation,
                nv=nv,
            ),
            body_position_task(
                R_WB=R_WB,
                p_WB=robot_state.p_WB,
                w_W=w_W,
                v_W=robot_state.v_W,
                p_BC=self._p_BC,
                p_ref=body_reference[3:6],
                v_ref=body_reference[9:12],
                kp=params.kp_body_position,
                kd=params.kd_body_position,
                nv=nv,
            ),
        ]
        swing = ~stance
        if swing.any():
            p_ref, v_ref, a_ref = references
            v_WF = (terms.J_feet @ robot_state.v).reshape(4, 3)
            tasks.append(
                foot_task(
                    J_feet=terms.J_feet,
                    J_feet_dot_v=terms.J_feet_dot_v,
                    rows=np.flatnonzero(np.repeat(swing, 3)),
                    p_WF=terms.p_WF[swing],
                    v_WF=v_WF[swing],
                    p_ref=p_ref[swing],
                    v_ref=v_ref[swing],
                    a_ref=a_ref[swing],
                    kp=params.kp_swing,
                    kd=params.kd_swing,
                )
            )
        return tasks

    def _calc_tick(
        self,
        base,
        joint_positions,
        joint_velocities,
        contact,
        foot_references,
        forces_mpc,
        body_reference,
        mass_scale=1.0,
        *,
        qp_fails=False,
    ) -> WholeBodyControllerSolution:
        robot_state = self._dynamics.state(base, joint_positions, joint_velocities)
        terms = self._terms(robot_state.q, robot_state.v)
        M, Minv, h = terms.M, terms.Minv, terms.h
        if mass_scale != 1.0:
            # Every link's mass and inertia scaled: M and h (C v + g) scale with them.
            M, Minv, h = M * mass_scale, Minv / mass_scale, h * mass_scale
        stance = contact > 0.5
        stance_rows = np.flatnonzero(np.repeat(stance, 3))
        references = foot_references.reshape(3, 4, 3)
        tasks = self._tasks(robot_state, terms, stance, references, body_reference)
        J_c = terms.J_feet[stance_rows]
        qddot_cmd, delta_q, qdot_cmd = self._hierarchy(
            Minv, J_c, terms.J_feet_dot_v[stance_rows], tasks
        )

        f_mpc = forces_mpc[stance_rows]
        if qp_fails:
            delta_a, delta_f, status = np.zeros(6), np.zeros(len(f_mpc)), "fallback: injected"
        else:
            delta_a, delta_f, status = self._solve_qp(M, h, qddot_cmd, J_c, f_mpc)
        f_stance = f_mpc + delta_f
        qddot = qddot_cmd.copy()
        qddot[0:6] += delta_a
        v_joints = self._dynamics.v_joints
        tau_unclamped = (M @ qddot + h - J_c.T @ f_stance)[v_joints]
        tau = np.minimum(np.maximum(tau_unclamped, -self._torque_limits), self._torque_limits)
        forces_W = np.zeros(12)
        forces_W[stance_rows] = f_stance
        q_desired = np.minimum(
            np.maximum(joint_positions + delta_q[v_joints], self._joint_lower), self._joint_upper
        )
        p_ref = np.where(stance[:, None], terms.p_WF, references[0])
        return WholeBodyControllerSolution(
            status=status,
            stance=stance,
            qddot_cmd=qddot_cmd,
            qddot=qddot,
            delta_q=delta_q,
            qdot_cmd=qdot_cmd,
            delta_a=delta_a,
            delta_f=delta_f,
            forces_W=forces_W.reshape(4, 3),
            tau_unclamped=tau_unclamped,
            tau=tau,
            q_desired=q_desired,
            v_desired=qdot_cmd[v_joints],
            p_WF=terms.p_WF,
            p_ref=p_ref,
            q=robot_state.q,
            v=robot_state.v,
            M=M,
            h=h,
            J_feet=terms.J_feet,
            J_feet_dot_v=terms.J_feet_dot_v,
        )
