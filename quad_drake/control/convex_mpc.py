"""Convex MPC of the single rigid body (paper section 2.1, eq. 1-4; Di Carlo et al. 2018).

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

`ConvexMpcProblem` is that QP alone (numpy + MathematicalProgram, built once and updated in
place each solve); `ConvexMpc` is the LeafSystem that re-solves it every dt.
"""

import dataclasses
import math
import time

import numpy as np
import scipy.sparse
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.timing import timed
from quad_drake.control.contact_force_limits import ContactForceLimits, clip_into_cone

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


def _skew(vector) -> np.ndarray:
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _rotation_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class ConvexMpcProblem:
    """The condensed convex-MPC QP (see module docstring), built once, updated per solve.

    Decision variables: U = [u_0, ..., u_{N-1}], u_k = forces of the 4 legs at step k.
    The MathematicalProgram (`self.prog`) holds one QuadraticCost, one LinearConstraint (the
    friction cone approximation of every leg and step: constant matrix; a swing leg's rows get an
    infinite bound) and one BoundingBoxConstraint (fz bounds, or zero for swing legs);
    `solve` only calls UpdateCoefficients and set_bounds on them.
    """

    def __init__(
        self,
        *,
        mass: float,
        inertia_B,
        params: ConvexMpcParams,
        force_limits: ContactForceLimits,
        solver: str = "clarabel",
    ):
        """mass [kg], inertia_B [kg m^2] (3x3, about the COM in the body frame); solver: one
        of SOLVERS."""
        params.validate()
        force_limits.validate()
        if solver not in SOLVERS:
            raise ValueError(
                f"solver: unknown solver '{solver}' (choose one of {', '.join(SOLVERS)})"
            )
        self.params = params
        self.force_limits = force_limits
        self.solver = solver
        self.mass = float(mass)
        self.inertia_B = np.array(inertia_B, dtype=float).reshape(3, 3)
        self.horizon_steps = params.horizon_steps
        self.dt = params.dt
        n = self.horizon_steps
        self.num_variables = FORCE_SIZE * n
        self._weights = np.tile(np.asarray(params.state_weights, dtype=float), n)
        self._k_index, self._j_index = np.tril_indices(n)  # pairs k >= j
        self._j_upper, self._l_upper = np.triu_indices(n)  # pairs j <= l
        self._alpha = params.force_weight
        # Friction pyramid, per leg: rows a with a f <= 0.
        self._cone_leg = force_limits.friction_rows()
        self._cone = scipy.sparse.kron(
            scipy.sparse.identity(NUM_LEGS * n), self._cone_leg, format="csc"
        )

        self.prog = MathematicalProgram()
        self.forces_variables = self.prog.NewContinuousVariables(self.num_variables, "f")
        self._cost = self.prog.AddQuadraticCost(
            np.eye(self.num_variables),
            np.zeros(self.num_variables),
            self.forces_variables,
            is_convex=True,
        )
        self._friction = self.prog.AddLinearConstraint(
            self._cone,
            np.full(self._cone.shape[0], -np.inf),
            np.zeros(self._cone.shape[0]),
            self.forces_variables,
        )
        self._friction_lower = np.full(self._cone.shape[0], -np.inf)
        self._bounds = self.prog.AddBoundingBoxConstraint(
            np.zeros(self.num_variables), np.zeros(self.num_variables), self.forces_variables
        )
        for binding, name in (
            (self._cost, "tracking_cost"),
            (self._friction, "friction"),
            (self._bounds, "force_bounds"),
        ):
            binding.evaluator().set_description(name)

        if solver == "osqp":
            self._solver = OsqpSolver()
            self._solver_options = SolverOptions()
            # Tighter than OSQP's 1e-3 defaults: the forces must carry m g to ~1e-4.
            # Polishing off: it prints to stdout when no constraint is active (standing).
            # A trot needs 200-800 iterations; more than 4000 is reported as a failure.
            for name, value in (
                ("eps_abs", 1e-6),
                ("eps_rel", 1e-6),
                ("polishing", 0),
                ("max_iter", 4000),
            ):
                self._solver_options.SetOption(OsqpSolver.id(), name, value)
        else:
            self._solver = ClarabelSolver()
            self._solver_options = SolverOptions()
        if solver == "clarabel_direct":
            import clarabel

            self._clarabel = clarabel
            self._clarabel_settings = clarabel.DefaultSettings()
            self._clarabel_settings.verbose = False
            self._clarabel_settings.presolve_enable = False
            self._clarabel_cache = {}
        if solver != "clarabel_direct" and not self._solver.available():
            raise ValueError(f"solver: {solver} is not available in this Drake build")

    # ----- model ---------------------------------------------------------------------------

    @staticmethod
    def attitude_maps(yaw: float):
        """(E_inv, R): the map from w_WB (W) to Euler-angle rates and the rotation that
        turns I_B into I_W; MIT's model, linearised about a level body: R_z(yaw) for both."""
        rotation = _rotation_z(yaw)
        return rotation.T, rotation

    def continuous_dynamics(self, r_feet, yaw: float):
        """A (13x13) and B (13x12) of eq. 4 for COM-to-foot vectors r_feet (4x3, world)."""
        r_feet = np.asarray(r_feet, dtype=float).reshape(NUM_LEGS, 3)
        euler_inv, rotation = self.attitude_maps(yaw)
        A = np.zeros((13, 13))
        A[0:3, 6:9] = euler_inv
        A[3:6, 9:12] = np.eye(3)
        A[11, 12] = -1.0
        inertia_W_inv = np.linalg.inv(rotation @ self.inertia_B @ rotation.T)
        B = np.zeros((13, FORCE_SIZE))
        for leg in range(NUM_LEGS):
            B[6:9, 3 * leg : 3 * leg + 3] = inertia_W_inv @ _skew(r_feet[leg])
            B[9:12, 3 * leg : 3 * leg + 3] = np.eye(3) / self.mass
        return A, B

    def discrete_dynamics(self, r_feet, yaw: float, dt: float | None = None):
        """A_d, B_d of one step: exact zero-order-hold discretisation of eq. 4.

        expm([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]]. That augmented matrix M has
        M^3 = 0 (rates drive angles/positions, forces and gravity drive rates, nothing
        drives forces or gravity), so the series stops: I + M dt + M^2 dt^2 / 2.
        """
        dt = self.dt if dt is None else dt
        A, B = self.continuous_dynamics(r_feet, yaw)
        A_d = np.eye(13) + A * dt + (A @ A) * (dt * dt / 2)
        B_d = B * dt + (A @ B) * (dt * dt / 2)
        return A_d, B_d

    def _prediction_blocks(self, x0, r_feet, yaw, mass_scale=1.0):
        """The condensed model in blocks (gravity row dropped), without forming B_qp.

        Returns free (N x 12: x_1..x_N with zero forces, i.e. A_qp x0) and D
        (N x N x 12 x 12): D[d, j] = A_d^d B_d,j, so block (k, j) of B_qp (state x_k+1,
        force u_j, j <= k) is D[k - j, j].
        """
        n = self.horizon_steps
        dt = self.dt
        A, _ = self.continuous_dynamics(np.zeros((NUM_LEGS, 3)), yaw)
        # A^3 = 0, so A_d^j = expm(A j dt) = I + A j dt + A^2 (j dt)^2 / 2.
        steps = dt * np.arange(n + 1)
        A2 = A @ A
        powers = (
            np.eye(13)[None]
            + steps[:, None, None] * A[None]
            + (steps[:, None, None] ** 2 / 2) * A2[None]
        )  # (N+1, 13, 13)
        # B_d per step (r may vary along the horizon).
        _, rotation = self.attitude_maps(yaw)
        # (mass_scale: the weighed robot's mass and inertia relative to the model's.)
        inertia_W_inv = np.linalg.inv(rotation @ self.inertia_B @ rotation.T) / mass_scale
        B = np.zeros((n, 13, FORCE_SIZE))
        skews = np.zeros((n, NUM_LEGS, 3, 3))
        skews[..., 0, 1] = -r_feet[..., 2]
        skews[..., 0, 2] = r_feet[..., 1]
        skews[..., 1, 0] = r_feet[..., 2]
        skews[..., 1, 2] = -r_feet[..., 0]
        skews[..., 2, 0] = -r_feet[..., 1]
        skews[..., 2, 1] = r_feet[..., 0]
        angular = inertia_W_inv[None, None] @ skews  # (N, 4, 3, 3)
        B[:, 6:9, :] = angular.transpose(0, 2, 1, 3).reshape(n, 3, FORCE_SIZE)
        B[:, 9:12, :] = np.tile(np.eye(3) / (self.mass * mass_scale), (1, NUM_LEGS))[None]
        B_d = B * dt + (A[None] @ B) * (dt * dt / 2)  # (N, 13, 12)
        D = powers[:n, None, :STATE_SIZE, :] @ B_d[None]  # (N, N, 12, 12)
        free = powers[1:, :STATE_SIZE, :] @ np.append(x0, GRAVITY)  # (N, 12)
        return free, D, powers[:n, :STATE_SIZE, :STATE_SIZE]

    def condensed_matrices(self, x0, r_feet, yaw: float):
        """A_qp x0 (12N) and B_qp (12N x 12N) as dense arrays (for analysis and tests;
        `solve` works on blocks). r_feet: N x 4 x 3 or 4 x 3."""
        n = self.horizon_steps
        free, D, _ = self._prediction_blocks(
            np.asarray(x0, dtype=float), self._r_feet_per_step(r_feet), yaw
        )
        B_qp = np.zeros((n, n, STATE_SIZE, FORCE_SIZE))
        B_qp[self._k_index, self._j_index] = D[self._k_index - self._j_index, self._j_index]
        return (
            free.reshape(-1),
            B_qp.transpose(0, 2, 1, 3).reshape(n * STATE_SIZE, n * FORCE_SIZE),
        )

    def qp_matrices(self, x0, x_reference, r_feet, yaw: float):
        """Hessian H and gradient g of the cost 0.5 U^T H U + g^T U (+ const):
        H = 2 (B_qp^T Q B_qp + alpha I), g = 2 B_qp^T Q (A_qp x0 - X_ref)."""
        hessian, gradient, _, _ = self._qp(
            np.asarray(x0, dtype=float),
            np.asarray(x_reference, dtype=float).reshape(self.horizon_steps, STATE_SIZE),
            self._r_feet_per_step(r_feet),
            yaw,
        )
        return hessian, gradient

    def _qp(self, x0, x_reference, r_feet, yaw, mass_scale=1.0):
        """H, g of `qp_matrices` plus the blocks to predict the states afterwards.

        Uses only 12x12 products (no large BLAS calls: OpenBLAS threads those, and under
        CPU load that turned a 2 ms solve into 20 ms at the 99th percentile):
        with P = A_d (12x12) and G_t = sum_{e<=t} (P^e)^T Q P^e,
        H_jl = (P^(l-j) B_j)^T G_(N-1-l) B_l for j <= l.
        """
        n = self.horizon_steps
        free, D, powers = self._prediction_blocks(x0, r_feet, yaw, mass_scale)
        weights = self._weights[:STATE_SIZE]
        weighted_powers = powers * weights[None, :, None]
        G = np.cumsum(powers.transpose(0, 2, 1) @ weighted_powers, axis=0)  # (N, 12, 12)
        B_steps = D[0]  # (N, 12, 12)
        C = G[::-1] @ B_steps  # C[l] = G_(N-1-l) B_l
        j_index, l_index = self._j_upper, self._l_upper
        blocks = D[l_index - j_index, j_index].transpose(0, 2, 1) @ C[l_index]
        H = np.zeros((n, n, FORCE_SIZE, FORCE_SIZE))
        H[j_index, l_index] = blocks
        H[l_index, j_index] = blocks.transpose(0, 2, 1)
        hessian = 2.0 * H.transpose(0, 2, 1, 3).reshape(n * FORCE_SIZE, n * FORCE_SIZE)
        hessian[np.diag_indices_from(hessian)] += 2.0 * self._alpha
        # g_j = 2 sum_{k >= j} D[k-j, j]^T Q (free_k - ref_k).
        error = (free - x_reference) * weights[None]
        k_index, j_lower = self._k_index, self._j_index
        terms = np.einsum("pab,pa->pb", D[k_index - j_lower, j_lower], error[k_index])
        gradient = np.zeros((n, FORCE_SIZE))
        np.add.at(gradient, j_lower, terms)
        return hessian, 2.0 * gradient.reshape(-1), free, D

    def _predict(self, free, D, forces):
        """x_1..x_N (N x 12) = A_qp x0 + B_qp U, from the blocks."""
        forces = forces.reshape(self.horizon_steps, FORCE_SIZE)
        k_index, j_index = self._k_index, self._j_index
        terms = np.einsum("pab,pb->pa", D[k_index - j_index, j_index], forces[j_index])
        predicted = free.copy()
        np.add.at(predicted, k_index, terms)
        return predicted

    def _r_feet_per_step(self, r_feet):
        n = self.horizon_steps
        r_feet = np.asarray(r_feet, dtype=float)
        if r_feet.size == NUM_LEGS * 3:
            return np.broadcast_to(r_feet.reshape(1, NUM_LEGS, 3), (n, NUM_LEGS, 3))
        return r_feet.reshape(n, NUM_LEGS, 3)

    # ----- solve ---------------------------------------------------------------------------

    def solve(
        self, x0, x_reference, r_feet, contact_table, yaw: float, *, mass_scale: float = 1.0
    ) -> ConvexMpcSolution:
        """Solves the QP for the current state (see class and module docstrings).

        x0: 12-state [roll, pitch, yaw, p_WCom, w_WB (W), v_WCom (W)].
        x_reference: N x 12 reference states for steps 1..N (the reference yaw is unwrapped
            to within pi of x0's yaw).
        r_feet: N x 4 x 3 (or 4 x 3, constant) COM-to-foot vectors in W, legs FR, FL, RR, RL.
        contact_table: N x 4, 1 = stance (force allowed) at step k, 0 = swing (force zero).
        yaw: yaw about which I_W and R_z are formed (usually x0's yaw).
        mass_scale: the robot's mass (and inertia) relative to the model's
            (estimation/mass_estimator.py).
        """
        start = time.perf_counter()
        n = self.horizon_steps
        x0 = np.asarray(x0, dtype=float).reshape(STATE_SIZE)
        x_reference = np.array(x_reference, dtype=float).reshape(n, STATE_SIZE)
        r_feet = self._r_feet_per_step(r_feet)
        stance = np.asarray(contact_table, dtype=float).reshape(n, NUM_LEGS)
        finite = (
            np.all(np.isfinite(x0))
            and np.all(np.isfinite(x_reference))
            and np.all(np.isfinite(r_feet))
            and np.all(np.isfinite(stance))
            and math.isfinite(yaw)
            and math.isfinite(mass_scale)
            and mass_scale > 0
        )
        if not finite:
            return ConvexMpcSolution(
                False, None, None, time.perf_counter() - start, "non-finite input"
            )
        stance = stance > 0.5
        x_reference[:, 2] = (
            x0[2] + np.remainder(x_reference[:, 2] - x0[2] + np.pi, 2 * np.pi) - np.pi
        )

        hessian, gradient, free, D = self._qp(x0, x_reference, r_feet, yaw, mass_scale)

        stance_variables = np.repeat(stance.reshape(-1), 3)
        lower = np.where(stance_variables, -np.inf, 0.0)
        upper = np.where(stance_variables, np.inf, 0.0)
        lower[2::3] = np.where(stance.reshape(-1), self.force_limits.fz_min, 0.0)
        upper[2::3] = np.where(stance.reshape(-1), self.force_limits.fz_max, 0.0)

        if self.solver == "clarabel_direct":
            forces, status = self._solve_clarabel_direct(hessian, gradient, stance_variables)
        else:
            # Swing-leg forces are fixed at zero by their bounds, so their rows and columns
            # of the cost do not change the solution; zeroing them (diagonal kept) lets the
            # solver's sparse KKT factorisation skip them (trot, Clarabel's own time:
            # 5.1 ms -> 1.5 ms).
            swing = np.flatnonzero(~stance_variables)
            if swing.size:
                diagonal_scale = (
                    float(np.mean(np.diag(hessian)[stance_variables]))
                    if swing.size < self.num_variables
                    else 1.0
                )
                hessian[swing, :] = 0.0
                hessian[:, swing] = 0.0
                hessian[swing, swing] = diagonal_scale
                gradient[swing] = 0.0
            self._cost.evaluator().UpdateCoefficients(hessian, gradient, 0.0, is_convex=True)
            self._bounds.evaluator().set_bounds(lower, upper)
            # Cone rows of swing legs (f = 0 already) are dropped by an infinite bound,
            # which keeps them out of the solver's KKT system.
            self._friction.evaluator().set_bounds(
                self._friction_lower,
                np.where(np.repeat(stance.reshape(-1), len(self._cone_leg)), 0.0, np.inf),
            )
            try:
                result = self._solver.Solve(self.prog, None, self._solver_options)
            except RuntimeError as error:  # e.g. the solver rejecting numerical data
                return ConvexMpcSolution(
                    False, None, None, time.perf_counter() - start, f"{self.solver}: {error}"
                )
            status = f"{self.solver}: {result.get_solution_result()}"
            forces = result.get_x_val() if result.is_success() else None
        if forces is None or not np.all(np.isfinite(forces)):
            return ConvexMpcSolution(
                False,
                None,
                None,
                time.perf_counter() - start,
                status if forces is None else status + " (non-finite)",
            )
        projected = self._project_onto_constraints(forces, stance_variables)
        correction = float(np.max(np.abs(projected - forces)))
        if correction > MAX_CONSTRAINT_CORRECTION:
            return ConvexMpcSolution(
                False,
                None,
                None,
                time.perf_counter() - start,
                f"{status} (constraints violated by {correction:.3g} N)",
                correction,
            )
        forces = projected
        predicted = self._predict(free, D, forces)
        return ConvexMpcSolution(
            True,
            forces.reshape(n, FORCE_SIZE),
            predicted,
            time.perf_counter() - start,
            status,
            correction,
        )

    def _project_onto_constraints(self, forces, stance_variables):
        """Removes the solvers' residual constraint violation (OSQP: ~1e-5 N; interior
        point: ~1e-10) so the plan satisfies the constraints exactly: swing legs exactly
        zero, fz in [fz_min, fz_max], the tangential force in the friction cone's
        approximation."""
        f = np.where(stance_variables, forces, 0.0).reshape(-1, 3)
        stance = stance_variables[2::3]
        limits = self.force_limits
        f[stance, 2] = np.clip(f[stance, 2], limits.fz_min, limits.fz_max)
        f = clip_into_cone(f, self._cone_leg)
        return f.reshape(-1)

    def _solve_clarabel_direct(self, hessian, gradient, stance_variables):
        """The same QP through the clarabel package, over the stance-leg forces only."""
        clarabel = self._clarabel
        index = np.flatnonzero(stance_variables)
        if index.size == 0:
            return np.zeros(self.num_variables), "clarabel_direct: no stance leg"
        A, b, columns, rows, column_starts = self._clarabel_structure(index.size // 3)
        # P: upper triangle of the stance block, compressed by column.
        P = scipy.sparse.csc_matrix(
            (hessian[index[rows], index[columns]], rows, column_starts),
            shape=(index.size, index.size),
        )
        solver = clarabel.DefaultSolver(
            P,
            gradient[index],
            A,
            b,
            [clarabel.NonnegativeConeT(A.shape[0])],
            self._clarabel_settings,
        )
        solution = solver.solve()
        status = f"clarabel_direct: {solution.status}"
        if solution.status != clarabel.SolverStatus.Solved:
            return None, status
        forces = np.zeros(self.num_variables)
        forces[index] = np.asarray(solution.x)
        return forces, status

    def _clarabel_structure(self, num_stance: int):
        """Constraint data and the P sparsity pattern for `num_stance` stance leg-steps."""
        if num_stance not in self._clarabel_cache:
            # Per stance leg-step: the cone's rows, fz <= fz_max and -fz <= -fz_min.
            leg_rows, leg_bounds = self.force_limits.foot_constraint_rows()
            A = scipy.sparse.kron(scipy.sparse.identity(num_stance), leg_rows, format="csc")
            b = np.tile(leg_bounds, num_stance)
            size = 3 * num_stance
            columns, rows = np.tril_indices(size)  # column-major upper triangle
            column_starts = np.concatenate([[0], np.cumsum(np.arange(1, size + 1))])
            self._clarabel_cache[num_stance] = (A, b, columns, rows, column_starts)
        return self._clarabel_cache[num_stance]


class ConvexMpc(LeafSystem):
    """Convex MPC of the lumped body (paper eq. 1-4): ground reaction forces for the feet.

    .. pydrake_system::

        name: convex_mpc
        input_ports:
        - base_state
        - reference_trajectory
        - foot_positions
        - contact_table
        - mass_scale (optional)
        output_ports:
        - foot_forces
        - predicted_trajectory
        - statistics

    Inputs (all vectors, world frame W):
      base_state (12): estimated [roll, pitch, yaw, p_WCom, w_WB, v_WCom]; the position is
          the centre of mass (the caller converts from the base origin).
      reference_trajectory (N*12): the reference states x_ref,1..x_ref,N at t + k dt,
          k = 1..N, row-major (step k's 12 values, then step k+1's).
      foot_positions (12): p_WF of FR, FL, RR, RL (r_i = p_WF,i - p_WCom, held constant over
          the horizon).
      contact_table (N*4): row-major, step-major: step k (over [t + k dt, t + (k+1) dt),
          k = 0..N-1) legs FR, FL, RR, RL; 1 = stance, 0 = swing.
      mass_scale (1, optional): the weighed mass relative to the model's
          (estimation/mass_estimator.py); the model's mass and inertia are scaled by it.
          Unconnected: 1.
    Outputs:
      foot_forces (12): the plan's force for the current time, step
          floor((t - plan_time) / dt) clipped to the horizon; ground reaction forces ON the
          robot in W, legs FR, FL, RR, RL (fx, fy, fz).
      predicted_trajectory (N*12): the model's states x_1..x_N under the plan, row-major.
      statistics (2): [solves attempted, failures].

    The QP is re-solved every params.dt (offset 0) and once at initialization. On failure
    (solver failure, or any non-finite input or result) the previous plan is kept, shifted
    by the steps elapsed since it was made (normally one: the previous plan's next step),
    and the failure counter is incremented. Before the first successful solve the plan is
    m g / 4 upward on each foot.
    """

    def __init__(
        self, *, robot, params: ConvexMpcParams, force_limits: ContactForceLimits, period: float
    ):
        """period [s]: the controller's rate, at which a change of the gait's contact is
        checked for (to re-plan at once)."""
        super().__init__()
        params.validate()
        self.set_name("convex_mpc")
        self._params = params
        self._n = n = params.horizon_steps
        self.problem = ConvexMpcProblem(
            mass=robot.mass,
            inertia_B=params.inertia_scale * robot.trunk_inertia_B,
            params=params,
            force_limits=force_limits,
        )

        self.base_state_input = self.DeclareVectorInputPort("base_state", STATE_SIZE)
        self.reference_trajectory_input = self.DeclareVectorInputPort(
            "reference_trajectory", n * STATE_SIZE
        )
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions", FORCE_SIZE)
        self.contact_table_input = self.DeclareVectorInputPort("contact_table", n * NUM_LEGS)
        self.mass_scale_input = self.DeclareVectorInputPort("mass_scale", 1)

        standing = np.tile([0.0, 0.0, robot.mass * GRAVITY / NUM_LEGS], NUM_LEGS * n)
        self._plan = self.DeclareDiscreteState(BasicVector(standing))
        self._plan_time = self.DeclareDiscreteState(1)
        self._predicted = self.DeclareDiscreteState(n * STATE_SIZE)
        self._statistics = self.DeclareDiscreteState(2)  # [solves, failures]
        # The contact table the plan was made for (to re-plan when the gait changes).
        self._plan_contact = self.DeclareDiscreteState(np.ones(n * NUM_LEGS))

        self._solve = timed("convex_mpc")(self._calc_update)
        self.DeclareInitializationDiscreteUpdateEvent(self._solve)
        # Re-plan every dt, and at once when a leg's planned contact changes from what the
        # plan assumed (a touchdown off the dt grid, early contact): a stale plan would give
        # a freshly landed leg no force for up to dt.
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._calc_maybe_replan)

        self.foot_forces_output = self.DeclareVectorOutputPort(
            "foot_forces",
            FORCE_SIZE,
            self._calc_foot_forces,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()},
        )
        self.predicted_trajectory_output = self.DeclareStateOutputPort(
            "predicted_trajectory", self._predicted
        )
        self.statistics_output = self.DeclareStateOutputPort("statistics", self._statistics)

    def _steps_since_plan(self, context) -> int:
        plan_time = context.get_discrete_state(self._plan_time).GetAtIndex(0)
        elapsed = (context.get_time() - plan_time) / self._params.dt
        return int(np.clip(math.floor(elapsed + 1e-6), 0, self._n - 1))

    def _calc_maybe_replan(self, context, state):
        plan_time = context.get_discrete_state(self._plan_time).GetAtIndex(0)
        due = context.get_time() - plan_time >= self._params.dt - 1e-9
        planned = (
            context.get_discrete_state(self._plan_contact)
            .get_value()
            .reshape(self._n, NUM_LEGS)[self._steps_since_plan(context)]
        )
        now = self.contact_table_input.Eval(context)[:NUM_LEGS]
        if due or np.any(planned != now):
            self._solve(context, state)

    def _calc_update(self, context, state):
        n = self._n
        x0 = self.base_state_input.Eval(context)
        x_reference = self.reference_trajectory_input.Eval(context).reshape(n, STATE_SIZE)
        p_WF = self.foot_positions_input.Eval(context).reshape(NUM_LEGS, 3)
        contact_table = self.contact_table_input.Eval(context).reshape(n, NUM_LEGS)
        solution = self.problem.solve(
            x0,
            x_reference,
            p_WF - x0[3:6],
            contact_table,
            float(x0[2]) if np.isfinite(x0[2]) else 0.0,
            mass_scale=(
                float(self.mass_scale_input.Eval(context)[0])
                if self.mass_scale_input.HasValue(context)
                else 1.0
            ),
        )

        statistics = context.get_discrete_state(self._statistics).get_value().copy()
        statistics[0] += 1
        if (
            solution.success
            and np.all(np.isfinite(solution.forces))
            and np.all(np.isfinite(solution.predicted_states))
        ):
            forces = solution.forces.reshape(-1)
            predicted = solution.predicted_states.reshape(-1)
            plan_time = context.get_time()
        else:
            statistics[1] += 1
            shift = self._steps_since_plan(context)
            old_plan_time = context.get_discrete_state(self._plan_time).GetAtIndex(0)
            forces = self._shifted(
                context.get_discrete_state(self._plan).get_value(), shift, FORCE_SIZE
            )
            predicted = self._shifted(
                context.get_discrete_state(self._predicted).get_value(), shift, STATE_SIZE
            )
            plan_time = old_plan_time + shift * self._params.dt
        state.get_mutable_vector(self._plan).SetFromVector(forces)
        if plan_time == context.get_time():
            state.get_mutable_vector(self._plan_contact).SetFromVector(contact_table.reshape(-1))
        state.get_mutable_vector(self._predicted).SetFromVector(predicted)
        state.get_mutable_vector(self._plan_time).SetAtIndex(0, plan_time)
        state.get_mutable_vector(self._statistics).SetFromVector(statistics)

    def _shifted(self, flat, shift: int, width: int) -> np.ndarray:
        """Rows shift.. of an N x width plan, the last row repeated to keep N rows."""
        rows = np.asarray(flat).reshape(self._n, width)
        index = np.minimum(np.arange(self._n) + shift, self._n - 1)
        return rows[index].reshape(-1)

    def _calc_foot_forces(self, context, output: BasicVector):
        plan = context.get_discrete_state(self._plan).get_value().reshape(self._n, FORCE_SIZE)
        output.SetFromVector(plan[self._steps_since_plan(context)])
