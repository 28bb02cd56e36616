"""The convex MPC's model of the single rigid body (paper section 2.1, eq. 1-4; Di Carlo et
al. 2018), its parameters and its solution.

The robot is one rigid body of the robot's total mass m and rotational inertia I_B (both read
from the model: the trunk link's inertia, scaled by params.inertia_scale; in stance the
torque-controlled legs do not rotate with the trunk, and the whole-robot composite inertia
made the closed loop unstable in simulation). Newton (eq. 1) and Euler (eq. 2) for that
body, with the orientation kinematics (eq. 3) linearised about roll = pitch = 0 and
w x (I w) ~ 0, give the linear model of eq. 4 with the gravity state x13 = g:

    x  = [Theta (roll, pitch, yaw), p_WCom, w_WB (world), v_WCom (world), g]      (13)
    d/dt x = A(yaw) x + B(yaw, r) u,   u = [f_FR, f_FL, f_RR, f_RL] (world)      (12)

    A: dTheta/dt = R_z(yaw)^T w,  dp/dt = v,  dv_z/dt = -x13
    B: dw/dt = I_W^-1 sum_i [r_i]x f_i,  dv/dt = sum_i f_i / m,  I_W = R_z I_B R_z^T

r_i is the vector from the COM to foot i (world) and f_i the ground reaction force ON the
robot (f_z > 0 pushes the body up). Each horizon step of length dt is discretised exactly
(the matrix exponential of [[A, B], [0, 0]] dt; that matrix is nilpotent of order 3, so the
exponential is I + M dt + M^2 dt^2 / 2 in closed form). The condensed QP over the forces of
the N steps, U (12 N), is

    min_U  sum_k ||x_k - x_ref,k||^2_Q + alpha ||u_k||^2     X = A_qp x0 + B_qp U
    s.t.   |f_x| <= mu f_z, |f_y| <= mu f_z                 (friction pyramid, world axes)
           f_z in [fz_min, fz_max] for stance legs, f = 0 for swing legs.

`ConvexMpcProblem` (control/convex_mpc_problem.py) is that QP alone, built once and updated
in place each solve; `ConvexMpc` (control/convex_mpc.py) is the LeafSystem that re-solves it
every dt.
"""

import dataclasses

import numpy as np

from quad_drake.common.parameters import parameter, validate_fields

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2]; the value of the 13th (gravity) state."""

NUM_LEGS = 4
STATE_SIZE = 12
"""[roll, pitch, yaw, p_WCom (3), w_WB in W (3), v_WCom in W (3)]."""

FORCE_SIZE = 3 * NUM_LEGS
"""[f_FR, f_FL, f_RR, f_RL], each (fx, fy, fz) in W."""

SOLVERS = ("clarabel", "osqp", "clarabel_direct")
"""ConvexMpcProblem's solvers: Drake's ClarabelSolver (the controller's) or OsqpSolver on the
MathematicalProgram, or the clarabel package directly (apps/bench.py compares them)."""

MAX_CONSTRAINT_CORRECTION = 1e-2
"""[N] A solution violating a constraint by more than this is treated as a failure."""

# MIT Cheetah's weights [0.25, 0.25, 10, 2, 2, 50, 0, 0, 0.3, 0.2, 0.2, 0.1] (alpha 1e-5)
# are too soft for this model: at equilibrium the first step's total fz is 2.9 % off m g and,
# with the A1's COM ~3 cm behind the foot centroid, alpha ||u||^2 (which prefers equal leg
# forces) wins against the pitch weight and leaves a ~0.9 N m pitching moment. These weights
# (close to the widely used A1 QP-MPC tuning [80, 80, 1, 0, 0, 270, 1, 1, 20, 20, 20, 20],
# with yaw and x/y position tracked too) give 1e-4 relative fz error and 3e-4 N m moment at
# equilibrium, and recover from 0.2 rad roll/pitch, 4 cm height, 1 rad/s, 0.3 m/s
# perturbations while standing or trotting in a nonlinear single-rigid-body simulation.
DEFAULT_STATE_WEIGHTS = [80.0, 80.0, 10.0, 10.0, 10.0, 300.0, 1.0, 1.0, 5.0, 20.0, 20.0, 20.0]


@dataclasses.dataclass
class ConvexMpcParams:
    """Parameters of the convex MPC (YAML key controller.mpc).

    horizon_steps: number N of horizon steps.
    dt [s]: length of one horizon step; the LeafSystem also re-solves every dt.
    state_weights: diagonal of Q, 12 values for roll, pitch, yaw, x, y, z, wx, wy, wz, vx,
        vy, vz (SI units, world frame; the gravity state is not weighted).
    force_weight: alpha, the weight of ||u||^2 [1/N^2] (> 0: the QP is strictly convex).
    inertia_scale: factor on the trunk's inertia. Measured on the A1 (J^T f legs, 0.5 m/s
        trot, 6 s): 1.0 left 0.26 rad rms pitch error and trot_fast fell; 2.5 gives 0.09 rad
        and trot_fast walks; from 4 on (and with the composite inertia, ~9x) roll diverges
        while standing. The trunk-only model under-estimates the moment the stance legs
        must make against the heavy legs' dynamics; F3's WBIC addresses the cause.
    """

    horizon_steps: int = parameter(10, minimum=1, integer=True)
    dt: float = parameter(0.03, greater_than=0.0, maximum=0.2, unit="s")
    state_weights: list[float] = parameter(
        default_factory=lambda: list(DEFAULT_STATE_WEIGHTS), minimum=0.0
    )
    force_weight: float = parameter(1e-5, greater_than=0.0, unit="1/N^2")
    inertia_scale: float = parameter(2.5, greater_than=0.0)

    def validate(self):
        prefix = "controller.mpc."
        validate_fields(self, prefix)
        if len(self.state_weights) != STATE_SIZE:
            raise ValueError(
                f"{prefix}state_weights: must have 12 values (roll, pitch, yaw, "
                f"x, y, z, wx, wy, wz, vx, vy, vz), got {len(self.state_weights)}"
            )


@dataclasses.dataclass
class ConvexMpcSolution:
    """The result of one `ConvexMpcProblem.solve`.

    success: the solver reported an optimal solution and it is finite.
    forces: N x 12 ground reaction forces on the robot, world frame, per step k = 0..N-1
        (applied over [t_k, t_k+1)), legs FR, FL, RR, RL (fx, fy, fz each); None on failure.
    predicted_states: N x 12 model states x_1..x_N under those forces; None on failure.
    solve_time_s: wall time of the whole call (QP update + solve + read-back).
    status: solver name and outcome, for logs.
    constraint_correction [N]: the largest change made projecting the solver's forces onto
        the constraints (its residual violation; > MAX_CONSTRAINT_CORRECTION is a failure).
    """

    success: bool
    forces: np.ndarray | None
    predicted_states: np.ndarray | None
    solve_time_s: float
    status: str = ""
    constraint_correction: float = 0.0
