"""The QP of eq. (5) (Kim et al. 2019; Cheetah's WBIC), over delta_a (6, the floating-base
rows of qddot) and delta_f (3 per stance foot):

    min delta_a^T Q1 delta_a + delta_f^T Q2 delta_f
    s.t. S_f (M (qddot_cmd + [delta_a; 0]) + h) = S_f J_c^T (f_MPC + delta_f)
         the force limits (friction pyramid, fz_min <= f_z <= fz_max) on f = f_MPC + delta_f.

The equality gives delta_a = b + A delta_f (M_ff is 6x6 and positive definite), which leaves
a small QP in delta_f; its unconstrained minimum (one linear solve) is the answer whenever it
satisfies the inequalities, else the QP is solved (the clarabel package). Any failure or
non-finite result falls back to f = f_MPC, delta_a = 0.
"""

import numpy as np
import scipy.sparse
from scipy.linalg import lapack

from quad_drake.control.contact_force_limits import (
    ContactForceLimits,
    clip_into_cone,
    friction_violation,
)

FEASIBILITY_TOLERANCE = 1e-9
"""[N] Slack allowed on the inequalities when accepting the closed-form minimum."""

MAX_CONSTRAINT_CORRECTION = 1e-3
"""[N] A QP solution violating a constraint by more than this is treated as a failure
(smaller violations, the solver's residuals, are projected away)."""


class ReactionForceQp:
    """The relaxation QP for one force-limits set and weights (clarabel solver objects are
    kept per stance count, their data overwritten each solve: scratch, not state)."""

    def __init__(self, *, force_limits: ContactForceLimits, q1, q2):
        """q1 (6): Q1's diagonal; q2 (3): Q2's diagonal per stance foot."""
        self._limits = force_limits
        self._cone_rows = force_limits.friction_rows()
        self._q1 = np.asarray(q1, dtype=float)
        self._q2_tiled = np.tile(np.asarray(q2, dtype=float), 4)
        self._solvers = {}

    def solve(self, M, h, qddot_cmd, J_c, f_mpc):
        """(delta_a, delta_f, status): status "closed_form", "clarabel", "no_contact" (no
        stance foot: delta_a is fixed by the equality) or "fallback: <why>"."""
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
        hessian.flat[:: n + 1] += self._q2_tiled[:n]
        gradient = Q1A.T @ b
        status = "closed_form"
        _, delta_f, info = lapack.dposv(hessian, -gradient)
        if info != 0 or not self._feasible(f_mpc + delta_f, FEASIBILITY_TOLERANCE):
            status = "clarabel"
            # Same minimiser, Hessian diagonal ~ 1: the solver's tolerances are relative to
            # the cost's scale, which the weights otherwise set (1e-8 gaps ~ 1e-3 N).
            scale = n / float(hessian.trace())
            delta_f, why = self._solve_clarabel(hessian * scale, gradient * scale, f_mpc)
            if delta_f is None or not np.all(np.isfinite(delta_f)):
                return np.zeros(6), np.zeros(n), f"fallback: {status}: {why}"
            projected = self.project(f_mpc + delta_f)
            correction = float(np.max(np.abs(projected - f_mpc - delta_f)))
            if correction > MAX_CONSTRAINT_CORRECTION:
                return (
                    np.zeros(6),
                    np.zeros(n),
                    f"fallback: {status}: constraints violated by {correction:.3g} N",
                )
            delta_f = projected - f_mpc
        return b + A @ delta_f, delta_f, status

    def _feasible(self, forces, tolerance) -> bool:
        f = forces.reshape(-1, 3)
        fz = f[:, 2]
        limits = self._limits
        tangential = friction_violation(f, self._cone_rows)
        return bool(
            fz.min() >= limits.fz_min - tolerance
            and fz.max() <= limits.fz_max + tolerance
            and tangential.max() <= tolerance
        )

    def project(self, forces) -> np.ndarray:
        """Clips fz into its bounds, then fx, fy into the pyramid (removes residuals)."""
        f = forces.reshape(-1, 3).copy()
        f[:, 2] = np.clip(f[:, 2], self._limits.fz_min, self._limits.fz_max)
        return clip_into_cone(f, self._cone_rows).reshape(-1)

    def _solve_clarabel(self, hessian, gradient, f_mpc):
        """The delta_f QP, min 0.5 x^T H x + g^T x s.t. G (f_MPC + x) <= g0, through the
        clarabel package; one solver per stance count, its data overwritten each solve."""
        import clarabel

        n = hessian.shape[0]
        if n not in self._solvers:
            foot, bounds = self._limits.foot_constraint_rows()
            G = scipy.sparse.kron(scipy.sparse.identity(n // 3), foot, format="csc")
            g0 = np.tile(bounds, n // 3)
            columns, rows = np.triu_indices(n)[1], np.triu_indices(n)[0]
            order = np.lexsort((rows, columns))  # column-major upper triangle
            rows, columns = rows[order], columns[order]
            column_starts = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            settings.presolve_enable = False
            settings.input_sparse_dropzeros = False
            settings.tol_gap_abs = settings.tol_gap_rel = 1e-10  # ~1e-6 N (default ~1e-4)
            P = scipy.sparse.csc_matrix((hessian[rows, columns], rows, column_starts), shape=(n, n))
            solver = clarabel.DefaultSolver(
                P, gradient, G, g0 - G @ f_mpc, [clarabel.NonnegativeConeT(G.shape[0])], settings
            )
            self._solvers[n] = (solver, G, g0, rows, columns)
        else:
            solver, G, g0, rows, columns = self._solvers[n]
            solver.update(P=hessian[rows, columns], q=gradient, b=g0 - G @ f_mpc)
        result = solver.solve()
        if result.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
            return None, str(result.status)
        return np.asarray(result.x), str(result.status)
