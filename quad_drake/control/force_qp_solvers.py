"""The two ways the convex MPC's condensed QP over the horizon's forces U is solved (built
once, updated in place each solve):

- `ProgramForceQp`: Drake's MathematicalProgram with one QuadraticCost, one LinearConstraint
  (the friction pyramid of every leg and step: a constant matrix, a swing leg's rows get an
  infinite bound) and one BoundingBoxConstraint (fz bounds, or zero for swing legs), solved
  by Drake's ClarabelSolver (the controller's) or OsqpSolver.
- `DirectClarabelForceQp`: the clarabel package over the stance-leg forces only, without
  Drake's per-solve overhead (apps/bench.py compares it).
"""

import numpy as np
import scipy.sparse
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions

from quad_drake.control.contact_force_limits import ContactForceLimits


class ProgramForceQp:
    """min 0.5 U^T H U + g^T U s.t. the pyramid and the force bounds, as one
    MathematicalProgram (`prog`) solved by Drake's "clarabel" or "osqp"."""

    def __init__(self, *, num_variables: int, cone_rows, solver: str):
        """num_variables: 3 per leg and step; cone_rows: one leg's pyramid rows (4 x 3)."""
        self.name = solver
        self._num_variables = num_variables
        self._cone_rows_per_leg = len(cone_rows)
        cone = scipy.sparse.kron(scipy.sparse.identity(num_variables // 3), cone_rows, format="csc")
        self.prog = MathematicalProgram()
        self.forces_variables = self.prog.NewContinuousVariables(num_variables, "f")
        self._cost = self.prog.AddQuadraticCost(
            np.eye(num_variables), np.zeros(num_variables), self.forces_variables, is_convex=True
        )
        self._friction = self.prog.AddLinearConstraint(
            cone, np.full(cone.shape[0], -np.inf), np.zeros(cone.shape[0]), self.forces_variables
        )
        self._friction_lower = np.full(cone.shape[0], -np.inf)
        self._bounds = self.prog.AddBoundingBoxConstraint(
            np.zeros(num_variables), np.zeros(num_variables), self.forces_variables
        )
        for binding, name in (
            (self._cost, "tracking_cost"),
            (self._friction, "friction"),
            (self._bounds, "force_bounds"),
        ):
            binding.evaluator().set_description(name)
        self._options = SolverOptions()
        if solver == "osqp":
            self._solver = OsqpSolver()
            # Tighter than OSQP's 1e-3 defaults: the forces must carry m g to ~1e-4.
            # Polishing off: it prints to stdout when no constraint is active (standing).
            # A trot needs 200-800 iterations; more than 4000 is reported as a failure.
            for name, value in (
                ("eps_abs", 1e-6),
                ("eps_rel", 1e-6),
                ("polishing", 0),
                ("max_iter", 4000),
            ):
                self._options.SetOption(OsqpSolver.id(), name, value)
        else:
            self._solver = ClarabelSolver()
        if not self._solver.available():
            raise ValueError(f"solver: {solver} is not available in this Drake build")

    def solve(self, hessian, gradient, lower, upper, stance_legs):
        """(forces or None, status). hessian, gradient are changed (swing rows zeroed);
        lower, upper: the variables' bounds; stance_legs: per leg and step, a bool."""
        stance_variables = np.repeat(stance_legs, 3)
        # Swing-leg forces are fixed at zero by their bounds, so their rows and columns of
        # the cost do not change the solution; zeroing them (diagonal kept) lets the
        # solver's sparse KKT factorisation skip them (trot, Clarabel's own time: 5.1 ms ->
        # 1.5 ms).
        swing = np.flatnonzero(~stance_variables)
        if swing.size:
            diagonal_scale = (
                float(np.mean(np.diag(hessian)[stance_variables]))
                if swing.size < self._num_variables
                else 1.0
            )
            hessian[swing, :] = 0.0
            hessian[:, swing] = 0.0
            hessian[swing, swing] = diagonal_scale
            gradient[swing] = 0.0
        self._cost.evaluator().UpdateCoefficients(hessian, gradient, 0.0, is_convex=True)
        self._bounds.evaluator().set_bounds(lower, upper)
        # Cone rows of swing legs (f = 0 already) are dropped by an infinite bound, which
        # keeps them out of the solver's KKT system.
        self._friction.evaluator().set_bounds(
            self._friction_lower,
            np.where(np.repeat(stance_legs, self._cone_rows_per_leg), 0.0, np.inf),
        )
        try:
            result = self._solver.Solve(self.prog, None, self._options)
        except RuntimeError as error:  # e.g. the solver rejecting numerical data
            return None, f"{self.name}: {error}"
        status = f"{self.name}: {result.get_solution_result()}"
        return (result.get_x_val() if result.is_success() else None), status


class DirectClarabelForceQp:
    """The same QP through the clarabel package, over the stance-leg forces only (constraint
    data kept per stance count: scratch, not state)."""

    def __init__(self, *, num_variables: int, force_limits: ContactForceLimits):
        import clarabel

        self.name = "clarabel_direct"
        self._clarabel = clarabel
        self._num_variables = num_variables
        self._force_limits = force_limits
        self._settings = clarabel.DefaultSettings()
        self._settings.verbose = False
        self._settings.presolve_enable = False
        self._structures = {}

    def solve(self, hessian, gradient, lower, upper, stance_legs):
        """(forces or None, status), as ProgramForceQp.solve (lower, upper unused: the
        bounds are the force limits' rows)."""
        clarabel = self._clarabel
        index = np.flatnonzero(np.repeat(stance_legs, 3))
        if index.size == 0:
            return np.zeros(self._num_variables), "clarabel_direct: no stance leg"
        A, b, columns, rows, column_starts = self._structure(index.size // 3)
        # P: upper triangle of the stance block, compressed by column.
        P = scipy.sparse.csc_matrix(
            (hessian[index[rows], index[columns]], rows, column_starts),
            shape=(index.size, index.size),
        )
        solver = clarabel.DefaultSolver(
            P, gradient[index], A, b, [clarabel.NonnegativeConeT(A.shape[0])], self._settings
        )
        solution = solver.solve()
        status = f"clarabel_direct: {solution.status}"
        if solution.status != clarabel.SolverStatus.Solved:
            return None, status
        forces = np.zeros(self._num_variables)
        forces[index] = np.asarray(solution.x)
        return forces, status

    def _structure(self, num_stance: int):
        """Constraint data and the P sparsity pattern for `num_stance` stance leg-steps."""
        if num_stance not in self._structures:
            # Per stance leg-step: the cone's rows, fz <= fz_max and -fz <= -fz_min.
            leg_rows, leg_bounds = self._force_limits.foot_constraint_rows()
            A = scipy.sparse.kron(scipy.sparse.identity(num_stance), leg_rows, format="csc")
            b = np.tile(leg_bounds, num_stance)
            size = 3 * num_stance
            columns, rows = np.tril_indices(size)  # column-major upper triangle
            column_starts = np.concatenate([[0], np.cumsum(np.arange(1, size + 1))])
            self._structures[num_stance] = (A, b, columns, rows, column_starts)
        return self._structures[num_stance]
