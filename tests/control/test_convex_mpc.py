"""Convex MPC (paper eq. 1-4): the QP, its exact discretisation, and the LeafSystem.

All forces are ground reaction forces ON the robot in the world frame, legs FR, FL, RR, RL;
states are [roll, pitch, yaw, p_WCom, w_WB, v_WCom] (world), as in quad_drake.control.convex_mpc.
"""

import dataclasses
import unittest

import numpy as np
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.systems.analysis import Simulator

from quad_drake.control.contact_force_limits import ContactForceLimits
from quad_drake.control.convex_mpc import ConvexMpc
from quad_drake.control.convex_mpc_problem import ConvexMpcProblem
from quad_drake.control.mpc_model import GRAVITY, ConvexMpcParams, ConvexMpcSolution
from quad_drake.robot.model import Robot, RobotConfig
from tests.mirror import MIRROR_STATE, MIRROR_VECTOR, MIRRORED_LEGS, mirror_legs

BASE_HEIGHT = 0.27
CONTROL_PERIOD = 0.002  # [s] the controller's rate (ConvexMpc's contact-change check)
# Solver-accuracy slack for inequality constraints (interior-point / ADMM residuals).
CONSTRAINT_SLACK = 1e-6
# Trot over the 10-step horizon: FR + RL in stance for 5 steps, then FL + RR.
TROT_TABLE = np.array([[1, 0, 0, 1]] * 5 + [[0, 1, 1, 0]] * 5, dtype=float)


def _skew(vector):
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class _StandingSetup:
    """The A1 standing level at BASE_HEIGHT, feet at the model's nominal stance."""

    @classmethod
    def setUpClass(cls):
        cls.robot = Robot(RobotConfig("a1"))
        cls.mass = cls.robot.mass
        cls.weight = cls.mass * GRAVITY
        p_WB = np.array([0.0, 0.0, BASE_HEIGHT])
        cls.p_WCom = p_WB + cls.robot.p_BCom_nominal
        cls.p_WF = cls.robot.nominal_p_BF + p_WB
        cls.r_feet = cls.p_WF - cls.p_WCom
        cls.x_standing = np.zeros(12)
        cls.x_standing[3:6] = cls.p_WCom

    def make_problem(self, *, solver="clarabel", inertia_B=None, **overrides):
        """The problem with the composite inertia (a plain test body; or inertia_B), and
        overrides of the force limits' or the MPC's parameters."""
        limits = {
            key: overrides.pop(key)
            for key in list(overrides)
            if key in ("friction_coefficient", "fz_min", "fz_max")
        }
        return ConvexMpcProblem(
            mass=self.mass,
            inertia_B=self.robot.composite_inertia_B if inertia_B is None else inertia_B,
            params=ConvexMpcParams(**overrides),
            force_limits=ContactForceLimits(**limits),
            solver=solver,
        )

    def solve(self, problem, x0=None, contact_table=None, r_feet=None):
        n = problem.horizon_steps
        x0 = self.x_standing if x0 is None else x0
        contact_table = np.ones((n, 4)) if contact_table is None else contact_table
        r_feet = self.r_feet if r_feet is None else r_feet
        solution = problem.solve(
            x0, np.tile(self.x_standing, (n, 1)), r_feet, contact_table, yaw=float(x0[2])
        )
        self.assertTrue(solution.success, solution.status)
        # The solver itself met the constraints (before the final projection) to within
        # its tolerance: OSQP (ADMM, eps 1e-6) ~1e-5 N, interior point ~1e-9 N.
        self.assertLess(solution.constraint_correction, 1e-4 if problem.solver == "osqp" else 1e-6)
        return solution

    def assert_pyramid_and_bounds(self, forces, contact_table, limits):
        f = forces.reshape(-1, 4, 3)
        stance = contact_table.reshape(-1, 4) > 0.5
        mu = limits.friction_coefficient
        fz = f[..., 2]
        self.assertTrue(np.all(np.abs(f[..., 0]) <= mu * fz + CONSTRAINT_SLACK))
        self.assertTrue(np.all(np.abs(f[..., 1]) <= mu * fz + CONSTRAINT_SLACK))
        self.assertTrue(np.all(fz[stance] >= limits.fz_min - CONSTRAINT_SLACK))
        self.assertTrue(np.all(fz[stance] <= limits.fz_max + CONSTRAINT_SLACK))


class TestParams(unittest.TestCase):
    def test_defaults_are_valid(self):
        params = ConvexMpcParams()
        params.validate()
        self.assertEqual(len(params.state_weights), 12)

    def test_bad_values_name_the_key(self):
        cases = {
            "horizon_steps": 0,
            "dt": -0.01,
            "state_weights": [1.0] * 11,
            "force_weight": 0.0,
            "inertia_scale": float("nan"),
        }
        for key, value in cases.items():
            with self.subTest(key=key):
                params = dataclasses.replace(ConvexMpcParams(), **{key: value})
                with self.assertRaisesRegex(ValueError, f"^controller.mpc.{key}: "):
                    params.validate()


class TestDiscretisation(_StandingSetup, unittest.TestCase):
    def test_exact_discretisation_matches_expm_and_euler(self):
        problem = self.make_problem()
        rng = np.random.default_rng(0)
        r_feet = self.r_feet + rng.uniform(-0.05, 0.05, (4, 3))
        yaw, dt = 0.7, problem.dt
        A, B = problem.continuous_dynamics(r_feet, yaw)
        A_d, B_d = problem.discrete_dynamics(r_feet, yaw)

        augmented = np.zeros((25, 25))
        augmented[:13, :13] = A
        augmented[:13, 13:] = B
        exponential = scipy.linalg.expm(augmented * dt)
        assert_allclose(A_d, exponential[:13, :13], rtol=0, atol=1e-12)
        assert_allclose(B_d, exponential[:13, 13:], rtol=0, atol=1e-12)

        # The same step by fine explicit Euler of dx/dt = A x + B u (u held over the step).
        x0 = np.append(rng.normal(size=12), GRAVITY)
        u = rng.uniform(-20, 60, 12)
        x = x0.copy()
        substeps = 20000
        for _ in range(substeps):
            x = x + (dt / substeps) * (A @ x + B @ u)
        # Euler's error is O(dt/substeps): ~1e-6 of the state change here.
        assert_allclose(A_d @ x0 + B_d @ u, x, rtol=0, atol=1e-5)

    def test_model_terms(self):
        """Eq. 4: dTheta = Rz^T w, dp = v, dv = f/m - g, dw = I_W^-1 r x f."""
        problem = self.make_problem()
        yaw = 0.4
        A, B = problem.continuous_dynamics(self.r_feet, yaw)
        c, s = np.cos(yaw), np.sin(yaw)
        R_z = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        assert_allclose(A[0:3, 6:9], R_z.T, atol=1e-15)
        assert_allclose(A[3:6, 9:12], np.eye(3))
        self.assertEqual(A[11, 12], -1.0)  # gravity state pulls v_z down
        inertia_W = R_z @ problem.inertia_B @ R_z.T
        for leg in range(4):
            assert_allclose(
                B[6:9, 3 * leg : 3 * leg + 3],
                np.linalg.solve(inertia_W, _skew(self.r_feet[leg])),
                atol=1e-12,
            )
            assert_allclose(B[9:12, 3 * leg : 3 * leg + 3], np.eye(3) / self.mass)

    def test_condensed_cost_matches_dense_formula(self):
        """solve() builds H, g from 12x12 blocks; they equal the dense condensed formulas
        H = 2 (B_qp^T Q B_qp + alpha I), g = 2 B_qp^T Q (A_qp x0 - X_ref)."""
        problem = self.make_problem()
        n = problem.horizon_steps
        rng = np.random.default_rng(2)
        r_feet = self.r_feet[None] + rng.uniform(-0.03, 0.03, (n, 4, 3))
        x0 = self.x_standing + rng.normal(scale=0.1, size=12)
        x_reference = np.tile(self.x_standing, (n, 1)) + rng.normal(scale=0.1, size=(n, 12))
        free, B_qp = problem.condensed_matrices(x0, r_feet, yaw=0.3)
        # Dense B_qp against the step-by-step model.
        x = np.append(x0, GRAVITY)
        for k in range(n):
            A_d, _ = problem.discrete_dynamics(r_feet[k], yaw=0.3)
            x = A_d @ x
            assert_allclose(free[12 * k : 12 * k + 12], x[:12], atol=1e-12)
        for j in range(n):
            _, B_d = problem.discrete_dynamics(r_feet[j], yaw=0.3)
            assert_allclose(B_qp[12 * j : 12 * j + 12, 12 * j : 12 * j + 12], B_d[:12], atol=1e-14)
        Q = np.diag(np.tile(problem.params.state_weights, n))
        hessian, gradient = problem.qp_matrices(x0, x_reference, r_feet, yaw=0.3)
        alpha = problem.params.force_weight
        assert_allclose(
            hessian, 2 * (B_qp.T @ Q @ B_qp + alpha * np.eye(12 * n)), rtol=1e-10, atol=1e-15
        )
        assert_allclose(
            gradient, 2 * B_qp.T @ Q @ (free - x_reference.reshape(-1)), rtol=1e-10, atol=1e-12
        )

    def test_predicted_states_follow_the_discrete_model(self):
        """The condensed prediction equals stepping A_d, B_d with per-step r_feet."""
        problem = self.make_problem()
        n = problem.horizon_steps
        rng = np.random.default_rng(1)
        r_feet = self.r_feet[None] + rng.uniform(-0.03, 0.03, (n, 4, 3))
        x0 = self.x_standing.copy()
        x0[[0, 1, 2]] = [0.05, -0.03, 0.3]
        x0[6:12] = rng.normal(scale=0.2, size=6)
        solution = self.solve(problem, x0=x0, contact_table=TROT_TABLE, r_feet=r_feet)
        x = np.append(x0, GRAVITY)
        for k in range(n):
            A_d, B_d = problem.discrete_dynamics(r_feet[k], yaw=x0[2])
            x = A_d @ x + B_d @ solution.forces[k]
            assert_allclose(solution.predicted_states[k], x[:12], rtol=0, atol=1e-10)


class TestConvexMpcProblem(_StandingSetup, unittest.TestCase):
    def test_standing_equilibrium(self):
        for solver in ("clarabel", "osqp", "clarabel_direct"):
            with self.subTest(solver=solver):
                problem = self.make_problem(solver=solver)
                solution = self.solve(problem)
                self.assertEqual(solution.forces.shape, (10, 12))
                self.assertEqual(solution.predicted_states.shape, (10, 12))
                f = solution.forces[0].reshape(4, 3)
                total = f.sum(axis=0)
                assert_allclose(total[2], self.weight, rtol=1e-3)
                # alpha ||u||^2 prefers equal leg forces while the COM is ~3 cm behind the
                # foot centroid, so equilibrium trades a tiny moment for force norm; 1e-3 N m
                # is a centre-of-pressure offset of 7 micrometres (1e-3 / (m g)), and is
                # ~1000x below the moment of the equal-force split (m g * 3.4 cm / 1 ~ 4.6
                # N m) a wrong lever arm or leg order would give.
                moment = np.cross(self.r_feet, f).sum(axis=0)
                assert_allclose(moment, np.zeros(3), atol=1e-3)
                assert_allclose(total[:2], np.zeros(2), atol=1e-2)
                self.assert_pyramid_and_bounds(
                    solution.forces, np.ones((10, 4)), problem.force_limits
                )
                # The body stays where it is (to 0.5 mm: the last steps' forces cost more
                # than their small effect on the horizon's end, so it sags ~0.1 mm there).
                assert_allclose(
                    solution.predicted_states[:, 3:6], np.tile(self.p_WCom, (10, 1)), atol=5e-4
                )

    def test_trot_swing_forces_are_zero(self):
        for solver in ("clarabel", "osqp", "clarabel_direct"):
            with self.subTest(solver=solver):
                problem = self.make_problem(solver=solver)
                solution = self.solve(problem, contact_table=TROT_TABLE)
                f = solution.forces.reshape(10, 4, 3)
                swing = TROT_TABLE < 0.5
                assert_array_equal(f[swing], np.zeros((int(swing.sum()), 3)))
                # The two stance legs carry the weight (first step).
                assert_allclose(f[0].sum(axis=0)[2], self.weight, rtol=0.05)
                self.assertTrue(np.all(f[~swing][:, 2] > 1.0))
                self.assert_pyramid_and_bounds(solution.forces, TROT_TABLE, problem.force_limits)

    def test_solvers_agree(self):
        """Clarabel (Drake), OSQP (Drake) and clarabel_direct solve the same QP.

        The Hessian's smallest eigenvalues are 2 alpha (= 2e-5): forces that exert no net
        wrench (legs pushing against each other) cost almost nothing, so solvers may differ
        there by ~0.1 N within tolerance. The predicted motion, which depends only on the
        net wrench, must agree closely.
        """
        x0 = self.x_standing.copy()
        x0[[1, 5, 9]] += [0.05, -0.01, 0.2]
        solutions = {
            solver: self.solve(self.make_problem(solver=solver), x0=x0, contact_table=TROT_TABLE)
            for solver in ("clarabel", "osqp", "clarabel_direct")
        }
        reference = solutions["clarabel"]
        for solver in ("osqp", "clarabel_direct"):
            with self.subTest(solver=solver):
                assert_allclose(
                    solutions[solver].predicted_states,
                    reference.predicted_states,
                    rtol=0,
                    atol=1e-4,
                )
                assert_allclose(solutions[solver].forces, reference.forces, rtol=0, atol=0.5)

    def test_friction_pyramid_is_active_when_sliding(self):
        """Stopping a body sliding sideways at 1 m/s needs more traction than mu = 0.3
        allows: the pyramid binds, |f_x|, |f_y| <= mu f_z."""
        for solver in ("clarabel", "osqp", "clarabel_direct"):
            with self.subTest(solver=solver):
                problem = self.make_problem(solver=solver, friction_coefficient=0.3)
                x0 = self.x_standing.copy()
                x0[9:11] = [1.0, -0.6]
                solution = self.solve(problem, x0=x0)
                self.assert_pyramid_and_bounds(
                    solution.forces, np.ones((10, 4)), problem.force_limits
                )
                f = solution.forces.reshape(-1, 3)
                ratio = np.abs(f[:, :2]).max(axis=1) / f[:, 2]
                self.assertAlmostEqual(ratio.max(), 0.3, delta=1e-3)
                # It brakes: net force against the velocity.
                total = solution.forces[0].reshape(4, 3).sum(axis=0)
                self.assertLess(total[0], -10.0)
                self.assertGreater(total[1], 5.0)

    def test_fz_min_binds_when_the_body_must_fall(self):
        """A body 4 cm too high and rising would like to pull on the ground; stance legs
        stop at fz_min (here 5 N), never below."""
        for solver in ("clarabel", "osqp", "clarabel_direct"):
            with self.subTest(solver=solver):
                problem = self.make_problem(solver=solver, fz_min=5.0)
                x0 = self.x_standing.copy()
                x0[5] += 0.04
                x0[11] = 0.5
                solution = self.solve(problem, x0=x0)
                self.assert_pyramid_and_bounds(
                    solution.forces, np.ones((10, 4)), problem.force_limits
                )
                fz = solution.forces.reshape(10, 4, 3)[..., 2]
                assert_allclose(fz[0], np.full(4, 5.0), atol=1e-3)

    def test_all_legs_in_swing_is_free_fall(self):
        """No stance leg: zero forces, and the exact discretisation predicts the ballistic
        motion exactly (z drops by g t^2 / 2, v_z = -g t)."""
        for solver in ("clarabel", "osqp", "clarabel_direct"):
            with self.subTest(solver=solver):
                problem = self.make_problem(solver=solver)
                solution = self.solve(problem, contact_table=np.zeros((10, 4)))
                assert_array_equal(solution.forces, np.zeros((10, 12)))
                t = problem.dt * np.arange(1, 11)
                assert_allclose(
                    solution.predicted_states[:, 5],
                    self.p_WCom[2] - GRAVITY * t**2 / 2,
                    rtol=0,
                    atol=1e-12,
                )
                assert_allclose(solution.predicted_states[:, 11], -GRAVITY * t, rtol=0, atol=1e-12)

    def test_low_body_pushes_up(self):
        problem = self.make_problem()
        x0 = self.x_standing.copy()
        x0[5] -= 0.02
        total = self.solve(problem, x0=x0).forces[0].reshape(4, 3).sum(axis=0)
        self.assertGreater(total[2], 1.1 * self.weight)

    def test_pitch_error_gives_corrective_moment(self):
        """Positive pitch (nose down about +y) needs a negative moment about y: the front
        legs push harder than the rear legs."""
        problem = self.make_problem()
        x0 = self.x_standing.copy()
        x0[1] = 0.05
        f = self.solve(problem, x0=x0).forces[0].reshape(4, 3)
        moment = np.cross(self.r_feet, f).sum(axis=0)
        self.assertLess(moment[1], -1.0)
        # The rear legs carry more when level (the COM is behind the foot centroid), so
        # compare the front-rear difference with the level case.
        front, rear = f[0:2, 2].sum(), f[2:4, 2].sum()
        level = self.solve(problem).forces[0].reshape(4, 3)
        self.assertGreater(front - rear, level[0:2, 2].sum() - level[2:4, 2].sum() + 5.0)

    def test_reference_yaw_is_unwrapped(self):
        """A reference yaw 2 pi away from the state's is the same heading: no turning."""
        problem = self.make_problem()
        x0 = self.x_standing.copy()
        x0[2] = np.pi - 0.01
        reference = np.tile(x0, (10, 1))
        reference[:, 2] = -np.pi + 0.01  # 0.02 rad ahead, across the wrap
        solution = problem.solve(x0, reference, self.r_feet, np.ones((10, 4)), yaw=x0[2])
        self.assertTrue(solution.success)
        self.assertLess(abs(solution.predicted_states[-1, 2] - x0[2]), 0.05)

    def test_non_finite_input_fails_cleanly(self):
        problem = self.make_problem()
        x0 = self.x_standing.copy()
        x0[4] = np.nan
        solution = problem.solve(
            x0, np.tile(self.x_standing, (10, 1)), self.r_feet, np.ones((10, 4)), yaw=0.0
        )
        self.assertFalse(solution.success)
        self.assertIsNone(solution.forces)

    def test_program_is_updated_in_place(self):
        problem = self.make_problem()
        prog = problem.prog
        counts = (len(prog.GetAllCosts()), len(prog.GetAllConstraints()), prog.num_vars())
        cost_evaluator = prog.quadratic_costs()[0].evaluator()
        first = self.solve(problem)
        for table in (TROT_TABLE, 1 - TROT_TABLE, np.ones((10, 4))):
            x0 = self.x_standing.copy()
            x0[5] -= 0.01
            self.solve(problem, x0=x0, contact_table=table)
        self.assertIs(problem.prog, prog)
        self.assertEqual(
            (len(prog.GetAllCosts()), len(prog.GetAllConstraints()), prog.num_vars()), counts
        )
        self.assertEqual(counts[:2], (1, 2))
        self.assertIs(prog.quadratic_costs()[0].evaluator(), cost_evaluator)
        # Solving the first problem again reproduces the first answer (no leftover state).
        assert_allclose(self.solve(problem).forces, first.forces, atol=1e-9)


class TestMirrorSymmetry(_StandingSetup, unittest.TestCase):
    def test_mirrored_problem_has_the_mirrored_plan(self):
        """The QP has no side of its own: mirroring its inputs (state, reference, feet,
        contact table) mirrors its forces and predicted states. The model's inertia is made
        mirror-symmetric for the test: the A1's products of inertia about x-y and y-z (0.1 %
        of its diagonal) are the one asymmetry it really has, and they move these forces by
        0.08 N; a sign slip (w_x not flipped) moves them by 9 N. Swapping the diagonals
        also checks that both trot phases plan alike."""
        inertia = self.robot.composite_inertia_B
        mirror = np.diag(MIRROR_VECTOR)
        inertia = 0.5 * (inertia + mirror @ inertia @ mirror)
        # An asymmetric moment: rolled, yawed, off to the side, turning while moving
        # forward and sideways; the reference moves on at 0.3 m/s, 0.1 m/s to the left.
        x0 = self.x_standing.copy()
        x0[[0, 1, 2, 4, 6, 8, 9, 10]] = [0.04, -0.02, 0.1, 0.015, 0.3, -0.2, 0.25, 0.08]
        n = 10
        steps = np.arange(1, n + 1)[:, None] * 0.03
        reference = np.tile(self.x_standing, (n, 1))
        reference[:, 2] = 0.1 + 0.5 * steps[:, 0]
        reference[:, 3:5] = self.x_standing[3:5] + steps * [0.3, 0.1]
        reference[:, 8:11] = [0.5, 0.3, 0.1]
        r_feet = self.r_feet + np.array([0.01, 0.0, 0.0]) * np.arange(4)[:, None]
        for solver in ("clarabel", "clarabel_direct"):
            with self.subTest(solver=solver):
                problem = ConvexMpcProblem(
                    mass=self.mass,
                    inertia_B=inertia,
                    params=ConvexMpcParams(),
                    force_limits=ContactForceLimits(),
                    solver=solver,
                )
                plain = problem.solve(x0, reference, r_feet, TROT_TABLE, yaw=float(x0[2]))
                mirrored = problem.solve(
                    MIRROR_STATE * x0,
                    MIRROR_STATE * reference,
                    mirror_legs(r_feet),
                    TROT_TABLE[:, MIRRORED_LEGS],
                    yaw=-float(x0[2]),
                )
                self.assertTrue(plain.success and mirrored.success)
                forces = plain.forces.reshape(n, 4, 3)
                # The plan is not trivially symmetric: the legs carry different forces.
                self.assertGreater(np.abs(forces[0, 0] - forces[0, 3] * MIRROR_VECTOR).max(), 1.0)
                assert_allclose(mirrored.forces.reshape(n, 4, 3), mirror_legs(forces), atol=1e-4)
                assert_allclose(
                    mirrored.predicted_states, MIRROR_STATE * plain.predicted_states, atol=1e-7
                )


class TestConvexMpcSystem(_StandingSetup, unittest.TestCase):
    def make_system(self, **param_overrides):
        dut = ConvexMpc(
            robot=self.robot,
            params=ConvexMpcParams(**param_overrides),
            force_limits=ContactForceLimits(),
            period=CONTROL_PERIOD,
        )
        context = dut.CreateDefaultContext()
        n = dut.problem.horizon_steps
        dut.base_state_input.FixValue(context, self.x_standing)
        dut.reference_trajectory_input.FixValue(context, np.tile(self.x_standing, n))
        dut.foot_positions_input.FixValue(context, self.p_WF.reshape(12))
        dut.contact_table_input.FixValue(context, np.ones(4 * n))
        dut.contact_input.FixValue(context, np.ones(4))
        return dut, context

    def test_ports(self):
        dut, _ = self.make_system()
        self.assertEqual(dut.get_name(), "convex_mpc")
        sizes = {
            dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
            for i in range(dut.num_input_ports())
        }
        self.assertEqual(
            sizes,
            {
                "base_state": 12,
                "reference_trajectory": 120,
                "foot_positions": 12,
                "contact_table": 40,
                "contact": 4,
                "mass_scale": 1,
            },
        )
        sizes = {
            dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
            for i in range(dut.num_output_ports())
        }
        self.assertEqual(sizes, {"foot_forces": 12, "predicted_trajectory": 120, "statistics": 2})

    def test_initialization_solves(self):
        dut, context = self.make_system()
        dut.ExecuteInitializationEvents(context)
        forces = dut.foot_forces_output.Eval(context).reshape(4, 3)
        assert_allclose(forces.sum(axis=0)[2], self.weight, rtol=1e-3)
        assert_allclose(np.cross(self.r_feet, forces).sum(axis=0), np.zeros(3), atol=1e-3)
        assert_allclose(dut.statistics_output.Eval(context), [1, 0])
        predicted = dut.predicted_trajectory_output.Eval(context).reshape(10, 12)
        assert_allclose(predicted[:, 3:6], np.tile(self.p_WCom, (10, 1)), atol=5e-4)

    def test_weighed_mass_scales_the_standing_forces(self):
        """With mass_scale k (the robot weighed k times its model) the plan carries k m g,
        with no moment: the model's mass and inertia are scaled, not its geometry."""
        for scale in (0.9, 1.2):
            with self.subTest(scale=scale):
                dut, context = self.make_system()
                dut.mass_scale_input.FixValue(context, [scale])
                dut.ExecuteInitializationEvents(context)
                forces = dut.foot_forces_output.Eval(context).reshape(4, 3)
                assert_allclose(forces.sum(axis=0)[2], scale * self.weight, rtol=1e-3)
                assert_allclose(
                    np.cross(self.r_feet, forces).sum(axis=0), np.zeros(3), atol=1e-3 * scale
                )
                predicted = dut.predicted_trajectory_output.Eval(context).reshape(10, 12)
                assert_allclose(predicted[:, 3:6], np.tile(self.p_WCom, (10, 1)), atol=5e-4)

    def test_periodic_solves_are_counted(self):
        dut, context = self.make_system()
        simulator = Simulator(dut, context)
        simulator.Initialize()
        simulator.AdvanceTo(0.1)
        # Initialization (t = 0), then every dt: 0.03, 0.06, 0.09 (the contact never
        # changes, so there is no extra re-plan).
        assert_allclose(dut.statistics_output.Eval(context), [4, 0])
        forces = dut.foot_forces_output.Eval(context).reshape(4, 3)
        assert_allclose(forces.sum(axis=0)[2], self.weight, rtol=1e-3)

    def test_failure_keeps_the_previous_plans_next_step(self):
        dut, context = self.make_system()
        dut.contact_table_input.FixValue(context, TROT_TABLE.reshape(-1))
        dut.contact_input.FixValue(context, TROT_TABLE[0])
        simulator = Simulator(dut, context)
        simulator.Initialize()
        simulator.AdvanceTo(0.015)  # the solve at initialization (t = 0) has run
        plan = self.make_problem(inertia_B=dut.problem.inertia_B).solve(
            self.x_standing, np.tile(self.x_standing, (10, 1)), self.r_feet, TROT_TABLE, yaw=0.0
        )
        assert_allclose(dut.foot_forces_output.Eval(context), plan.forces[0], atol=1e-9)
        predicted_before = dut.predicted_trajectory_output.Eval(context).reshape(10, 12)

        bad_state = self.x_standing.copy()
        bad_state[5] = np.nan
        dut.base_state_input.FixValue(context, bad_state)
        simulator.AdvanceTo(0.045)  # the solve at t = 0.03 fails
        assert_allclose(dut.statistics_output.Eval(context), [2, 1])
        forces = dut.foot_forces_output.Eval(context)
        self.assertTrue(np.all(np.isfinite(forces)))
        assert_allclose(forces, plan.forces[1], atol=1e-9)
        predicted = dut.predicted_trajectory_output.Eval(context).reshape(10, 12)
        assert_allclose(predicted[:-1], predicted_before[1:], atol=1e-12)
        assert_allclose(predicted[-1], predicted_before[-1], atol=1e-12)

        simulator.AdvanceTo(0.075)  # fails again: two steps into the old plan
        assert_allclose(dut.statistics_output.Eval(context), [3, 2])
        assert_allclose(dut.foot_forces_output.Eval(context), plan.forces[2], atol=1e-9)

    def test_injected_failure_takes_the_failure_path_in_its_window(self):
        dut = ConvexMpc(
            robot=self.robot,
            params=ConvexMpcParams(),
            force_limits=ContactForceLimits(),
            period=CONTROL_PERIOD,
            failures=[(0.02, 0.05)],
        )
        context = dut.CreateDefaultContext()
        n = dut.problem.horizon_steps
        dut.base_state_input.FixValue(context, self.x_standing)
        dut.reference_trajectory_input.FixValue(context, np.tile(self.x_standing, n))
        dut.foot_positions_input.FixValue(context, self.p_WF.reshape(12))
        dut.contact_table_input.FixValue(context, TROT_TABLE.reshape(-1))
        dut.contact_input.FixValue(context, TROT_TABLE[0])
        simulator = Simulator(dut, context)
        simulator.Initialize()
        simulator.AdvanceTo(0.015)
        plan = dut.predicted_trajectory_output.Eval(context).copy()
        simulator.AdvanceTo(0.045)  # the solve at 0.03 is inside the window: it fails
        assert_allclose(dut.statistics_output.Eval(context), [2, 1])
        predicted = dut.predicted_trajectory_output.Eval(context).reshape(n, 12)
        assert_allclose(predicted[:-1], plan.reshape(n, 12)[1:], atol=1e-12)
        simulator.AdvanceTo(0.075)  # 0.06: after the window, solved again
        assert_allclose(dut.statistics_output.Eval(context), [3, 1])

    def test_nan_plan_is_a_failure(self):
        """A 'successful' solution containing NaN must not reach the output."""
        dut, context = self.make_system()
        dut.ExecuteInitializationEvents(context)
        good = dut.foot_forces_output.Eval(context).copy()
        nan_solution = ConvexMpcSolution(
            True, np.full((10, 12), np.nan), np.full((10, 12), np.nan), 0.0, "mock"
        )
        dut.problem.solve = lambda *args, **kwargs: nan_solution
        dut.ExecuteInitializationEvents(context)
        assert_allclose(dut.statistics_output.Eval(context), [2, 1])
        forces = dut.foot_forces_output.Eval(context)
        self.assertTrue(np.all(np.isfinite(forces)))
        assert_allclose(forces, good)
        self.assertTrue(np.all(np.isfinite(dut.predicted_trajectory_output.Eval(context))))

    def test_outputs_are_cached_between_updates(self):
        """Outputs depend on the stored plan (and time), not on the inputs: new input values
        (which change every plant step in the diagram) do not invalidate them."""
        dut, context = self.make_system()
        dut.ExecuteInitializationEvents(context)
        ports = (dut.foot_forces_output, dut.predicted_trajectory_output, dut.statistics_output)
        for port in ports:
            port.Eval(context)
        x = self.x_standing.copy()
        x[5] += 0.01
        dut.base_state_input.FixValue(context, x)
        dut.foot_positions_input.FixValue(context, self.p_WF.reshape(12) + 0.01)
        for port in ports:
            self.assertFalse(port.cache_entry().is_out_of_date(context), port.get_name())
        context.SetTime(0.01)
        self.assertTrue(dut.foot_forces_output.cache_entry().is_out_of_date(context))
        self.assertFalse(dut.statistics_output.cache_entry().is_out_of_date(context))


if __name__ == "__main__":
    unittest.main()


class TestReplanOnContactChange(unittest.TestCase):
    def test_contact_change_off_the_grid_triggers_a_solve(self):
        """A touchdown between two dt-periodic solves re-plans at once, so the freshly
        landed leg gets a force before the next periodic solve."""
        robot = Robot(RobotConfig("a1"))
        dut = ConvexMpc(
            robot=robot,
            params=ConvexMpcParams(),
            force_limits=ContactForceLimits(),
            period=CONTROL_PERIOD,
        )
        context = dut.CreateDefaultContext()
        p_WCom = np.array([0.0, 0.0, 0.27]) + robot.p_BCom_nominal
        x0 = np.concatenate([np.zeros(3), p_WCom, np.zeros(6)])
        dut.base_state_input.FixValue(context, x0)
        dut.reference_trajectory_input.FixValue(context, np.tile(x0, 10))
        p_WF = robot.nominal_p_BF + np.array([0.0, 0.0, 0.27])
        dut.foot_positions_input.FixValue(context, p_WF.reshape(-1))
        swing_FR = np.tile([0.0, 1.0, 1.0, 1.0], 10)
        dut.contact_table_input.FixValue(context, swing_FR)
        dut.contact_input.FixValue(context, swing_FR[:4])
        simulator = Simulator(dut, context)
        simulator.Initialize()
        simulator.AdvanceTo(0.011)
        self.assertEqual(dut.foot_forces_output.Eval(context)[2], 0.0)
        # FR touches down at 0.011.
        dut.contact_table_input.FixValue(context, np.ones(40))
        dut.contact_input.FixValue(context, np.ones(4))
        simulator.AdvanceTo(0.015)
        self.assertGreater(dut.foot_forces_output.Eval(context)[2], 10.0)
        assert_allclose(dut.statistics_output.Eval(context), [2, 0])
