"""The convex MPC's condensed QP (paper eq. 1-4; Di Carlo et al. 2018), built once and
updated in place each solve: the single rigid body's linear model (control/convex_mpc.py's
module docstring), its exact discretisation over the horizon, the condensed cost, and the
forces' QP (control/force_qp_solvers.py).
"""

import math
import time

import numpy as np

from quad_drake.control.contact_force_limits import ContactForceLimits, clip_into_cone
from quad_drake.control.force_qp_solvers import DirectClarabelForceQp, ProgramForceQp
from quad_drake.control.mpc_model import (
    FORCE_SIZE,
    GRAVITY,
    MAX_CONSTRAINT_CORRECTION,
    NUM_LEGS,
    SOLVERS,
    STATE_SIZE,
    ConvexMpcParams,
    ConvexMpcSolution,
)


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
        if solver == "clarabel_direct":
            self._force_qp = DirectClarabelForceQp(
                num_variables=self.num_variables, force_limits=force_limits
            )
        else:
            self._force_qp = ProgramForceQp(
                num_variables=self.num_variables, cone_rows=self._cone_leg, solver=solver
            )
            self.prog = self._force_qp.prog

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

        forces, status = self._force_qp.solve(hessian, gradient, lower, upper, stance.reshape(-1))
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
