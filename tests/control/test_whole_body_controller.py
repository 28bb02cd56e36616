"""WBIC (paper eq. 5): the task hierarchy, the QP and the torques, checked against Drake.

The swing feet's references come from the swing controller (control/swing_controller.py, its
own tests in test_swing_controller.py) fed the same inputs, as in the controller diagram: the
WBIC's foot_references input is fixed to its foot_references output.

Forces are ground reaction forces ON the robot in W, legs FR, FL, RR, RL; joint vectors in
project order. The dynamics checks use Drake's MultibodyPlant (independent of the
controller's Pinocchio terms): with Drake's v = [w_WB, v_WB (W), joints], the controller's
Pinocchio acceleration qddot = [d/dt v_B, d/dt w_B (B), joints] maps to
vdot = [R wdot_B, R (vdot_B + w_B x v_B), joints].
"""

import dataclasses
import unittest

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator

from quad_drake.common.config_loading import load_typed
from quad_drake.control import motor_command
from quad_drake.control.contact_force_limits import ContactForceLimits
from quad_drake.control.controller_config import ControllerConfig
from quad_drake.control.swing_controller import SwingController, SwingParams
from quad_drake.control.swing_trajectory import swing_reference
from quad_drake.control.whole_body_controller import WholeBodyController, WholeBodyControllerParams
from quad_drake.robot.leg_kinematics import foot_positions_in_base
from quad_drake.robot.model import Robot, RobotConfig
from tests.a1_plant import a1_plant, random_base_state
from tests.mirror import MIRROR_STATE, MIRROR_VECTOR, MIRRORED_LEGS, mirror_joints, mirror_legs

GRAVITY = 9.81
INPUT_SIZES = {
    "base_state": 13,
    "joint_positions": 12,
    "joint_velocities": 12,
    "contact": 4,
    "foot_references": 36,
    "foot_forces": 12,
    "body_reference": 12,
}
SWING_INPUTS = (
    "base_state",
    "joint_positions",
    "joint_velocities",
    "contact",
    "swing_progress",
    "swing_duration",
    "footholds",
    "swing_heights",
)
CONSTRAINT_SLACK = 1e-7  # [N] solver residual allowed on the friction pyramid / fz bounds


@dataclasses.dataclass
class Inputs:
    """One set of controller inputs (Drake conventions, see module docstring): the WBIC's,
    and the swing controller's that give its foot_references."""

    base_state: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    contact: np.ndarray
    swing_progress: np.ndarray
    swing_duration: np.ndarray
    footholds: np.ndarray
    foot_forces: np.ndarray
    body_reference: np.ndarray
    # <= 0: the swing controller's own height (the footstep planner's "height unknown").
    swing_heights: np.ndarray = dataclasses.field(default_factory=lambda: np.full(4, -1.0))


class TestWholeBodyController(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fixture = a1_plant()
        cls.robot, cls.plant, cls.instance = fixture.robot, fixture.plant, fixture.instance
        cls.maps, cls.plant_context, cls.feet = fixture.maps, fixture.plant_context, fixture.feet
        cls.weight = cls.robot.mass * GRAVITY
        cls.swing = SwingController(robot=cls.robot, params=SwingParams())

    # ----- helpers -------------------------------------------------------------------------

    def make_dut(self, **overrides):
        dut = WholeBodyController(
            robot=self.robot,
            params=WholeBodyControllerParams(**overrides),
            force_limits=ContactForceLimits(),
        )
        return dut, dut.CreateDefaultContext()

    def foot_references(self, inputs: Inputs, swing_context=None) -> np.ndarray:
        """The swing controller's foot_references (36) for these inputs. swing_context: the
        swing controller's context (its lift-off latch); by default a fresh one, where every
        swing leg lifts off here (as in a fresh monolithic WBIC before)."""
        if swing_context is None:
            swing_context = self.swing.CreateDefaultContext()
        for name in SWING_INPUTS:
            self.swing.GetInputPort(name).FixValue(swing_context, getattr(inputs, name))
        return self.swing.foot_references_output.Eval(swing_context).copy()

    def fix(self, dut, context, inputs: Inputs, swing_context=None):
        for name in INPUT_SIZES:
            if name != "foot_references":
                dut.GetInputPort(name).FixValue(context, getattr(inputs, name))
        dut.foot_references_input.FixValue(context, self.foot_references(inputs, swing_context))

    def set_plant_state(self, inputs: Inputs):
        maps = self.maps
        q = np.zeros(maps.nq)
        q[maps.drake_q_base : maps.drake_q_base + 4] = inputs.base_state[0:4]
        q[maps.drake_q_base + 4 : maps.drake_q_base + 7] = inputs.base_state[4:7]
        q[maps.drake_q_joints] = inputs.joint_positions
        v = np.zeros(maps.nv)
        v[maps.drake_v_base : maps.drake_v_base + 3] = inputs.base_state[7:10]
        v[maps.drake_v_base + 3 : maps.drake_v_base + 6] = inputs.base_state[10:13]
        v[maps.drake_v_joints] = inputs.joint_velocities
        self.plant.SetPositions(self.plant_context, self.instance, q)
        self.plant.SetVelocities(self.plant_context, self.instance, v)

    def foot_positions_W(self, inputs: Inputs) -> np.ndarray:
        self.set_plant_state(inputs)
        world = self.plant.world_frame()
        return np.array(
            [
                self.plant.CalcPointsPositions(
                    self.plant_context, foot, np.zeros(3), world
                ).reshape(3)
                for foot in self.feet
            ]
        )

    def drake_dynamics(self, inputs: Inputs):
        """M, C v - tau_g, the feet's J (3x18 each, wrt v) and Jdot v (3 each), in Drake."""
        self.set_plant_state(inputs)
        plant, context, world = self.plant, self.plant_context, self.plant.world_frame()
        M = plant.CalcMassMatrix(context)
        bias = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
        J = [
            plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, foot, np.zeros(3), world, world
            )
            for foot in self.feet
        ]
        J_dot_v = [
            plant.CalcBiasTranslationalAcceleration(
                context, JacobianWrtVariable.kV, foot, np.zeros(3), world, world
            ).reshape(3)
            for foot in self.feet
        ]
        return M, bias, J, J_dot_v

    def drake_vdot(self, inputs: Inputs, qddot_pinocchio) -> np.ndarray:
        """Drake's vdot from the controller's Pinocchio qddot (module docstring)."""
        maps = self.maps
        R_WB = self.rotation(inputs)
        w_B = R_WB.T @ inputs.base_state[7:10]
        v_B = R_WB.T @ inputs.base_state[10:13]
        vdot = np.zeros(maps.nv)
        vdot[maps.drake_v_base : maps.drake_v_base + 3] = R_WB @ qddot_pinocchio[3:6]
        vdot[maps.drake_v_base + 3 : maps.drake_v_base + 6] = R_WB @ (
            qddot_pinocchio[0:3] + np.cross(w_B, v_B)
        )
        vdot[maps.drake_v_joints] = qddot_pinocchio[maps.pinocchio_v_joints]
        return vdot

    @staticmethod
    def rotation(inputs: Inputs) -> np.ndarray:
        return RotationMatrix(Quaternion(inputs.base_state[0:4])).matrix()

    def body_state(self, inputs: Inputs) -> np.ndarray:
        """The body reference that equals the current state: [rpy, p_WC, w, v_WC]."""
        R_WB = self.rotation(inputs)
        r_W = R_WB @ self.robot.p_BCom_nominal
        w_W = inputs.base_state[7:10]
        return np.concatenate(
            [
                RollPitchYaw(RotationMatrix(R_WB)).vector(),
                inputs.base_state[4:7] + r_W,
                w_W,
                inputs.base_state[10:13] + np.cross(w_W, r_W),
            ]
        )

    def static_forces(self, inputs: Inputs) -> np.ndarray:
        """The forces (12, zero for swing legs) that balance the floating-base rows of
        Drake's dynamics at rest (least squares, minimum norm): f_MPC consistent with the
        dynamics."""
        _, bias, J, _ = self.drake_dynamics(inputs)
        stance = inputs.contact > 0.5
        base = slice(self.maps.drake_v_base, self.maps.drake_v_base + 6)
        J_c = np.vstack([J[leg] for leg in range(4) if stance[leg]])
        f = np.linalg.lstsq(J_c[:, base].T, bias[base], rcond=None)[0]
        forces = np.zeros(12)
        forces[np.repeat(stance, 3)] = f
        return forces

    def standing_inputs(self, *, height_offset=0.0, roll=0.0) -> Inputs:
        """The A1 at its nominal stance, at rest, feet on the ground (z = foot radius) unless
        the base is moved, all legs in stance, f_MPC = the static forces, body reference =
        the nominal (unmoved) state."""
        robot = self.robot
        p_WB = np.array([0.0, 0.0, robot.nominal_base_height])
        nominal = Inputs(
            base_state=np.concatenate([[1.0, 0, 0, 0], p_WB, np.zeros(6)]),
            joint_positions=robot.nominal_joint_positions.copy(),
            joint_velocities=np.zeros(12),
            contact=np.ones(4),
            swing_progress=np.zeros(4),
            swing_duration=np.full(4, 0.15),
            footholds=(robot.nominal_p_BF + p_WB).reshape(12),
            foot_forces=np.zeros(12),
            body_reference=np.zeros(12),
        )
        nominal.body_reference = self.body_state(nominal)
        quaternion = RotationMatrix(RollPitchYaw(roll, 0.0, 0.0)).ToQuaternion().wxyz()
        nominal.base_state[0:4] = quaternion
        nominal.base_state[6] += height_offset
        nominal.foot_forces = self.static_forces(nominal)
        return nominal

    def diagonal_swing_inputs(self, *, progress: float):
        """Standing inputs with FL and RR in swing at `progress`, their footholds 6 cm
        ahead of the feet: (inputs, feet p_WF0 4x3, footholds 4x3)."""
        inputs = self.standing_inputs()
        inputs.contact = np.array([1.0, 0.0, 0.0, 1.0])
        inputs.foot_forces = self.static_forces(inputs)
        inputs.swing_progress = np.array([0.0, progress, progress, 0.0])
        p_WF0 = self.foot_positions_W(inputs)
        footholds = p_WF0.copy()
        footholds[[1, 2], 0] += 0.06
        inputs.footholds = footholds.reshape(12)
        return inputs, p_WF0, footholds

    def random_inputs(self, rng, *, min_stance=2) -> Inputs:
        """Random attitude (within 0.3 rad), joints near nominal, random velocities, a random
        contact pattern with >= min_stance stance legs, swing phases and footholds, a body
        reference near the state, and f_MPC near static, sometimes outside the cone."""
        robot = self.robot
        while True:
            contact = (rng.uniform(size=4) < 0.6).astype(float)
            if contact.sum() >= min_stance:
                break
        base = random_base_state(rng, robot)
        inputs = Inputs(
            base_state=base,
            joint_positions=robot.nominal_joint_positions + rng.uniform(-0.25, 0.25, 12),
            joint_velocities=rng.normal(scale=2.0, size=12),
            contact=contact,
            swing_progress=rng.uniform(size=4),
            swing_duration=rng.uniform(0.1, 0.3, 4),
            footholds=np.zeros(12),
            foot_forces=np.zeros(12),
            body_reference=np.zeros(12),
        )
        inputs.footholds = (
            self.foot_positions_W(inputs) + rng.uniform(-0.08, 0.08, (4, 3))
        ).reshape(12)
        inputs.body_reference = self.body_state(inputs) + rng.normal(scale=0.02, size=12)
        forces = np.tile([0.0, 0.0, self.weight / contact.sum()], 4).reshape(4, 3)
        forces += rng.normal(scale=10.0, size=(4, 3))
        if rng.uniform() < 0.4:  # push some legs outside the friction pyramid / fz bounds
            leg = rng.integers(4)
            forces[leg, 0] = rng.choice([-1, 1]) * 2.0 * abs(forces[leg, 2])
        if rng.uniform() < 0.2:
            forces[rng.integers(4), 2] = rng.choice([-20.0, 200.0])
        forces[contact < 0.5] = 0.0
        inputs.foot_forces = forces.reshape(12)
        return inputs

    def update(self, dut, context):
        """One periodic tick, applied to the context; returns the new motor command."""
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
        return dut.motor_command_output.Eval(context)

    def assert_dynamics_hold(self, inputs: Inputs, solution):
        """Drake's equations of motion with the solution's qddot and forces: the floating-
        base rows hold and the joint rows are the solution's (unclamped) torques."""
        M, bias, J, _ = self.drake_dynamics(inputs)
        vdot = self.drake_vdot(inputs, solution.qddot)
        generalized = M @ vdot + bias - sum(J[leg].T @ solution.forces_W[leg] for leg in range(4))
        base = slice(self.maps.drake_v_base, self.maps.drake_v_base + 6)
        assert_allclose(generalized[base], np.zeros(6), atol=1e-6)
        assert_allclose(solution.tau_unclamped, generalized[self.maps.drake_v_joints], atol=1e-6)

    # ----- parameters and ports ------------------------------------------------------------

    def test_params(self):
        """Gains and weights load from YAML; a bad value, NaN or infinity is refused naming
        its key (controller.whole_body.<key>; the force limits' and the period's moved to
        controller.force_limits.<key> and controller.period; the swing keys' are in
        test_swing_controller.py), by validate() and by the constructor."""
        WholeBodyControllerParams().validate()
        params = load_typed(
            schema=WholeBodyControllerParams, data="kp_swing: 250\nweight_delta_a: [0.5]\n"
        )
        self.assertEqual(params.kp_swing, 250.0)
        assert_array_equal(params.q1(), np.full(6, 0.5))
        for key, value in (
            ("weight_delta_a", [1.0, 2.0]),
            ("weight_delta_f", [0.0]),
            ("kp_swing", -1.0),
            ("kd_swing", np.nan),
            ("kp_body_orientation", np.inf),
            ("weight_delta_a", [np.nan]),
            ("kd_joint_stance", -0.1),
        ):
            with self.assertRaisesRegex(ValueError, rf"controller\.whole_body\.{key}"):
                WholeBodyControllerParams(**{key: value}).validate()
        with self.assertRaisesRegex(ValueError, r"controller\.whole_body\.kp_swing"):
            WholeBodyController(
                robot=self.robot,
                params=WholeBodyControllerParams(kp_swing=np.nan),
                force_limits=ContactForceLimits(),
            )
        for key, value in (("fz_max", -1.0), ("friction_coefficient", 0.0), ("fz_min", np.nan)):
            with self.assertRaisesRegex(ValueError, rf"controller\.force_limits\.{key}"):
                WholeBodyController(
                    robot=self.robot,
                    params=WholeBodyControllerParams(),
                    force_limits=ContactForceLimits(**{key: value}),
                )
        with self.assertRaisesRegex(ValueError, r"controller\.period"):
            ControllerConfig(period=0.0).validate()

    def test_ports(self):
        dut, _ = self.make_dut()
        self.assertEqual(dut.get_name(), "whole_body_controller")
        self.assertEqual(
            {
                dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
                for i in range(dut.num_input_ports())
            },
            # optional, unfixed here:
            {**INPUT_SIZES, "mass_scale": 1},
        )
        self.assertEqual(
            {
                dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
                for i in range(dut.num_output_ports())
            },
            {"motor_command": 60, "statistics": 3},
        )

    # ----- standing ------------------------------------------------------------------------

    def test_standing_needs_no_relaxation(self):
        inputs = self.standing_inputs()
        # The static forces carry the weight (a check on the test's f_MPC).
        self.assertAlmostEqual(inputs.foot_forces[2::3].sum(), self.weight, delta=1e-9)
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        solution = dut.calc_solution(context)
        self.assertEqual(solution.status, "closed_form")
        assert_allclose(solution.qddot_cmd, np.zeros(18), atol=1e-9)
        assert_allclose(solution.delta_a, np.zeros(6), atol=1e-9)
        assert_allclose(solution.delta_f, np.zeros(12), atol=1e-9)
        assert_allclose(solution.forces_W.reshape(12), inputs.foot_forces, atol=1e-9)
        self.assert_dynamics_hold(inputs, solution)
        # Standing torques are the static ones: g_j - J_j^T f (Drake).
        command = self.update(dut, context)
        q_des, v_des, kp, kd, tau = motor_command.unpack(command)
        assert_allclose(tau, solution.tau, atol=1e-12)
        assert_allclose(q_des, inputs.joint_positions, atol=1e-9)
        assert_allclose(v_des, np.zeros(12), atol=1e-9)
        params = WholeBodyControllerParams()
        assert_array_equal(kp, np.full(12, params.kp_joint_stance))
        assert_array_equal(kd, np.full(12, params.kd_joint_stance))
        # Pinocchio's feet are Drake's (the controller's frames and mapping).
        assert_allclose(solution.p_WF, self.foot_positions_W(inputs), atol=1e-9)
        # A stance foot's reference is itself.
        assert_allclose(solution.p_ref, solution.p_WF, atol=1e-12)

    def test_weighed_mass_scales_the_dynamics(self):
        """With mass_scale k and the MPC's forces for k m g (the robot weighed k times its
        model), standing still needs no relaxation and every torque is k times the
        model's: gravity and the foot forces both scale."""
        inputs = self.standing_inputs()
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        plain = dut.calc_solution(context)
        scale = 1.1
        dut.GetInputPort("foot_forces").FixValue(context, scale * inputs.foot_forces)
        dut.GetInputPort("mass_scale").FixValue(context, [scale])
        solution = dut.calc_solution(context)
        self.assertEqual(solution.status, "closed_form")
        assert_allclose(solution.delta_f, np.zeros(12), atol=1e-9)
        assert_allclose(solution.delta_a, np.zeros(6), atol=1e-9)
        assert_allclose(solution.tau, scale * plain.tau, rtol=1e-9, atol=1e-9)
        # Without the scale, the same forces are more than the model's weight: relaxed.
        dut.GetInputPort("mass_scale").FixValue(context, [1.0])
        self.assertGreater(np.abs(dut.calc_solution(context).delta_f).max(), 1.0)

    # ----- dynamics, tasks and constraints in random states --------------------------------

    def test_random_states_dynamics_and_constraints(self):
        """In random states: the dynamics hold, the forces keep their limits and the torques
        the robot's, the command is finite; both the closed form and the QP are used and
        counted. (The swing controller ticks along: its lift-off latch carries over from
        one state to the next, as the monolithic WBIC's did.)"""
        rng = np.random.default_rng(7)
        force_limits = ContactForceLimits()
        dut, context = self.make_dut()
        swing_context = self.swing.CreateDefaultContext()
        limits = self.robot.torque_limits
        statuses = []
        for _ in range(40):
            inputs = self.random_inputs(rng)
            self.fix(dut, context, inputs, swing_context)
            solution = dut.calc_solution(context)
            statuses.append(solution.status)
            self.assertTrue(solution.ok, solution.status)
            self.assert_dynamics_hold(inputs, solution)
            f = solution.forces_W
            stance = inputs.contact > 0.5
            assert_array_equal(f[~stance], 0.0)
            fz = f[stance, 2]
            self.assertTrue(np.all(fz >= force_limits.fz_min - CONSTRAINT_SLACK), fz)
            self.assertTrue(np.all(fz <= force_limits.fz_max + CONSTRAINT_SLACK), fz)
            self.assertTrue(
                np.all(
                    np.abs(f[stance, 0:2])
                    <= force_limits.friction_coefficient * fz[:, None] + CONSTRAINT_SLACK
                ),
                f,
            )
            command = self.update(dut, context)
            swing_context.SetDiscreteState(
                self.swing.EvalUniquePeriodicDiscreteUpdate(swing_context)
            )
            tau = motor_command.unpack(command)[4]
            self.assertTrue(np.all(np.isfinite(command)))
            self.assertTrue(np.all(np.abs(tau) <= limits + 1e-12))
            assert_allclose(tau, np.clip(solution.tau_unclamped, -limits, limits))
        # Both paths ran: feasible closed-form minima and QP solves (f_MPC outside the cone).
        self.assertIn("closed_form", statuses)
        self.assertIn("clarabel", statuses)
        statistics = dut.statistics_output.Eval(context)
        assert_array_equal(statistics[0:2], [40, 0])
        self.assertEqual(dut.qp_solve_count(context), statuses.count("clarabel"))

    def test_mirrored_inputs_give_mirrored_commands(self):
        """No side of its own: with y -> -y (legs FR <-> FL and RR <-> RL, hip angles,
        velocities and torques negated as the A1's hip axes all point along +x; the base's
        roll, yaw, y and their rates negated) the motor command is the mirror image.

        The A1 itself is not exactly symmetric: its trunk's centre of mass sits 4 mm to the
        left and the trunk has small products of inertia, which move these torques by up
        to 0.46 N m (measured). So the controller here gets the A1 with the trunk made
        symmetric (its legs already mirror each other in the URDF), and the mirror must
        hold to solver precision."""
        import pinocchio

        robot = Robot(RobotConfig("a1"))
        model = robot.pinocchio_model
        trunk = model.inertias[1]  # the free-flyer's body: the trunk and what is fixed to it
        lever = np.array(trunk.lever) * [1.0, 0.0, 1.0]
        inertia = np.array(trunk.inertia)
        inertia[[0, 1, 1, 2], [1, 0, 2, 1]] = 0.0
        model.inertias[1] = pinocchio.Inertia(trunk.mass, lever, inertia)
        self.robot = robot  # body_state and random_inputs use the symmetric COM

        def vectors(a):
            return mirror_legs(np.asarray(a).reshape(4, 3)).reshape(12)

        def mirrored(inputs):
            # [quaternion wxyz, p_WB, w_WB, v_WB]: the rotation M R M is (w, -x, y, -z).
            base = inputs.base_state * np.concatenate(
                [[1, -1, 1, -1], MIRROR_VECTOR, [-1, 1, -1], MIRROR_VECTOR]
            )
            legs = MIRRORED_LEGS
            return Inputs(
                base_state=base,
                joint_positions=mirror_joints(inputs.joint_positions),
                joint_velocities=mirror_joints(inputs.joint_velocities),
                contact=inputs.contact[legs],
                swing_progress=inputs.swing_progress[legs],
                swing_duration=inputs.swing_duration[legs],
                footholds=vectors(inputs.footholds),
                foot_forces=vectors(inputs.foot_forces),
                body_reference=MIRROR_STATE * inputs.body_reference,
                swing_heights=inputs.swing_heights[legs],
            )

        rng = np.random.default_rng(3)
        leg_order = np.arange(12).reshape(4, 3)[MIRRORED_LEGS].reshape(12)
        for _ in range(6):
            inputs = self.random_inputs(rng)
            commands = []
            for case in (inputs, mirrored(inputs)):
                dut, context = self.make_dut()  # (self.robot is the symmetric one)
                self.fix(dut, context, case)
                commands.append(motor_command.unpack(self.update(dut, context)))
            (q, v, kp, kd, tau), (q_m, v_m, kp_m, kd_m, tau_m) = commands
            self.assertGreater(np.ptp(tau), 2.0)  # the legs' torques differ
            assert_allclose(tau_m, mirror_joints(tau), atol=1e-6)
            assert_allclose(q_m, mirror_joints(q), atol=1e-9)
            assert_allclose(v_m, mirror_joints(v), atol=1e-9)
            assert_array_equal(kp_m, kp[leg_order])
            assert_array_equal(kd_m, kd[leg_order])

    def test_tasks_are_achieved(self):
        """Away from singularities the hierarchy achieves every task: stance feet do not
        accelerate, swing feet follow their commanded accelerations, the body tasks theirs
        (all checked with Drake's kinematics)."""
        rng = np.random.default_rng(3)
        params = WholeBodyControllerParams()
        swing_params = SwingParams()
        for contact in ([1, 0, 0, 1], [0, 1, 1, 0], [1, 1, 1, 0], [1, 1, 1, 1]):
            inputs = self.random_inputs(rng)
            inputs.contact = np.array(contact, dtype=float)
            dut, context = self.make_dut()  # fresh latch: swing legs lift off here
            self.fix(dut, context, inputs)
            solution = dut.calc_solution(context)
            _, _, J, J_dot_v = self.drake_dynamics(inputs)
            vdot = self.drake_vdot(inputs, solution.qddot_cmd)
            v = self.plant.GetVelocities(self.plant_context, self.instance)
            p_WF = self.foot_positions_W(inputs)
            v_WF = [J[leg] @ v for leg in range(4)]
            footholds = inputs.footholds.reshape(4, 3) - [0.0, 0.0, swing_params.touchdown_depth]
            p_ref, v_ref, a_ref = swing_reference(
                p_WF, footholds, swing_params.height, inputs.swing_progress, inputs.swing_duration
            )
            for leg in range(4):
                acceleration = J[leg] @ vdot + J_dot_v[leg]
                if contact[leg]:
                    expected = np.zeros(3)
                else:
                    expected = (
                        a_ref[leg]
                        + params.kp_swing * (p_ref[leg] - p_WF[leg])
                        + params.kd_swing * (v_ref[leg] - v_WF[leg])
                    )
                    assert_allclose(solution.p_ref[leg], p_ref[leg], atol=1e-12)
                assert_allclose(
                    acceleration,
                    expected,
                    atol=1e-4 * max(1.0, np.max(np.abs(expected))),
                    err_msg=f"contact {contact} leg {leg}",
                )
            # Body orientation: wdot_W = Kp log(R_ref R^T) + Kd (w_ref - w).
            w_W = inputs.base_state[7:10]
            R_WB = self.rotation(inputs)
            R_ref = RollPitchYaw(inputs.body_reference[0:3]).ToRotationMatrix()
            error = (R_ref @ RotationMatrix(R_WB).inverse()).ToAngleAxis()
            expected = (
                params.kp_body_orientation * error.axis() * error.angle()
                + params.kd_body_orientation * (inputs.body_reference[6:9] - w_W)
            )
            base = self.maps.drake_v_base
            assert_allclose(
                vdot[base : base + 3], expected, atol=1e-4 * max(1.0, np.max(np.abs(expected)))
            )
            # Body position of C = p_WB + R p_BC: a_C = a_B + wdot x r + w x (w x r).
            r_W = R_WB @ self.robot.p_BCom_nominal
            a_C = (
                vdot[base + 3 : base + 6]
                + np.cross(vdot[base : base + 3], r_W)
                + np.cross(w_W, np.cross(w_W, r_W))
            )
            p_WC = inputs.base_state[4:7] + r_W
            v_WC = inputs.base_state[10:13] + np.cross(w_W, r_W)
            expected = params.kp_body_position * (
                inputs.body_reference[3:6] - p_WC
            ) + params.kd_body_position * (inputs.body_reference[9:12] - v_WC)
            assert_allclose(a_C, expected, atol=1e-4 * max(1.0, np.max(np.abs(expected))))

            # The kinematic hierarchy: delta_q achieves the position errors and qdot_cmd the
            # reference velocities (stance feet: zero), to first order.
            for vector, targets in (
                (
                    solution.delta_q,
                    (
                        p_ref - p_WF,
                        R_ref @ RotationMatrix(R_WB).inverse(),
                        inputs.body_reference[3:6] - p_WC,
                    ),
                ),
                (
                    solution.qdot_cmd,
                    (v_ref, inputs.body_reference[6:9], inputs.body_reference[9:12]),
                ),
            ):
                feet_targets, orientation_target, position_target = targets
                if isinstance(orientation_target, RotationMatrix):
                    angle_axis = orientation_target.ToAngleAxis()
                    orientation_target = angle_axis.axis() * angle_axis.angle()
                drake_vector = self.drake_vdot(inputs, vector) * 0.0
                drake_vector[base : base + 3] = R_WB @ vector[3:6]
                drake_vector[base + 3 : base + 6] = R_WB @ vector[0:3]
                drake_vector[self.maps.drake_v_joints] = vector[self.maps.pinocchio_v_joints]
                for leg in range(4):
                    expected = np.zeros(3) if contact[leg] else feet_targets[leg]
                    assert_allclose(J[leg] @ drake_vector, expected, atol=1e-6)
                assert_allclose(drake_vector[base : base + 3], orientation_target, atol=1e-6)
                assert_allclose(
                    drake_vector[base + 3 : base + 6]
                    + np.cross(drake_vector[base : base + 3], r_W),
                    position_target,
                    atol=1e-6,
                )

    def test_flight_phase(self):
        """No stance leg: no forces, delta_a alone satisfies the floating-base rows."""
        rng = np.random.default_rng(2)
        inputs = self.random_inputs(rng)
        inputs.contact = np.zeros(4)
        inputs.foot_forces = np.zeros(12)
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        solution = dut.calc_solution(context)
        self.assertEqual(solution.status, "no_contact")
        assert_array_equal(solution.forces_W, 0.0)
        self.assert_dynamics_hold(inputs, solution)
        command = self.update(dut, context)
        self.assertTrue(np.all(np.isfinite(command)))

    def test_near_singular_swing_leg(self):
        """A swing leg with an almost straight knee asked to reach further down: the
        singularity-robust damping keeps its joint step and accelerations bounded."""
        for calf in (-1e-3, 0.0):
            inputs = self.standing_inputs()
            inputs.contact = np.array([1.0, 1.0, 1.0, 0.0])
            inputs.joint_positions[10:12] = [0.0, calf]
            inputs.foot_forces = self.static_forces(inputs)
            footholds = self.foot_positions_W(inputs)
            footholds[3, 2] -= 0.05
            inputs.footholds = footholds.reshape(12)
            inputs.swing_progress[3] = 0.9
            dut, context = self.make_dut()
            self.fix(dut, context, inputs)
            solution = dut.calc_solution(context)
            self.assertTrue(solution.ok, solution.status)
            self.assertLess(np.max(np.abs(solution.delta_q)), 0.1, calf)
            self.assertLess(np.max(np.abs(solution.qddot_cmd)), 1e3, calf)
            self.assert_dynamics_hold(inputs, solution)

    def test_swing_joint_targets(self):
        """A swing leg's joint targets put its foot on the reference (to first order) and
        the swing gains are used. (The swing references and the lift-off latch themselves:
        test_swing_controller.py.)"""
        params = WholeBodyControllerParams()
        swing_params = SwingParams()
        inputs, p_WF0, footholds = self.diagonal_swing_inputs(progress=0.1)
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        command = self.update(dut, context)
        q_des, _, kp, kd, _ = motor_command.unpack(command)
        p_ref, _, _ = swing_reference(
            p_WF0,
            footholds - [0.0, 0.0, swing_params.touchdown_depth],
            swing_params.height,
            inputs.swing_progress,
            inputs.swing_duration,
        )
        p_BF = foot_positions_in_base(self.robot, q_des)
        R_WB = self.rotation(inputs)
        p_WF_des = inputs.base_state[4:7] + p_BF @ R_WB.T
        for leg in (1, 2):
            self.assertGreater(np.linalg.norm(p_ref[leg] - p_WF0[leg]), 0.005)
            assert_allclose(p_WF_des[leg], p_ref[leg], atol=1e-3)
        assert_allclose(p_WF_des[[0, 3]], p_WF0[[0, 3]], atol=1e-6)
        assert_allclose(dut.calc_solution(context).p_ref[[1, 2]], p_ref[[1, 2]], atol=1e-12)
        assert_array_equal(
            kp,
            np.repeat(
                [
                    params.kp_joint_stance,
                    params.kp_joint_swing,
                    params.kp_joint_swing,
                    params.kp_joint_stance,
                ],
                3,
            ),
        )
        assert_array_equal(
            kd,
            np.repeat(
                [
                    params.kd_joint_stance,
                    params.kd_joint_swing,
                    params.kd_joint_swing,
                    params.kd_joint_stance,
                ],
                3,
            ),
        )

    def test_closed_form_is_the_qp_optimum(self):
        """Where the closed-form minimum is feasible it is the QP's optimum: the QP solved
        by clarabel (the closed form refused by a test-only injection) finds it too."""
        rng = np.random.default_rng(11)
        dut, context = self.make_dut()
        forced, forced_context = self.make_dut()
        forced._qp._feasible = lambda *args: False  # test-only injection: always the QP
        cases = 0
        while cases < 3:
            inputs = self.random_inputs(rng)
            self.fix(dut, context, inputs)
            self.fix(forced, forced_context, inputs)
            reference = dut.calc_solution(context)
            if reference.status != "closed_form":
                continue
            cases += 1
            solution = forced.calc_solution(forced_context)
            self.assertEqual(solution.status, "clarabel")
            assert_allclose(solution.forces_W, reference.forces_W, atol=1e-5)
            assert_allclose(solution.delta_a, reference.delta_a, atol=1e-5)

    # ----- corrective action ---------------------------------------------------------------

    def test_low_body_pushes_up(self):
        """The base 2 cm below its reference: the commanded base acceleration points up
        (Kp e) and the solved forces carry about the momentum rate of that raise on top of
        the weight (default weights: forces adapt). With MIT Cheetah's weights (which trust
        f_MPC) the forces stay near f_MPC and delta_a absorbs the difference instead."""
        inputs = self.standing_inputs(height_offset=-0.02)
        params = WholeBodyControllerParams()
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        solution = dut.calc_solution(context)
        base_acceleration_W = self.rotation(inputs) @ solution.qddot_cmd[0:3]
        self.assertAlmostEqual(base_acceleration_W[2], params.kp_body_position * 0.02, delta=1e-6)
        self.assertGreater(solution.qddot[2], 0.0)
        extra = solution.forces_W[:, 2].sum() - self.weight
        # Less than m a (the legs' COM rises less than the body's), but most of it.
        self.assertGreater(extra, 0.5 * self.robot.mass * 2.0)
        self.assertLess(extra, self.robot.mass * 2.0)
        self.assertLess(np.linalg.norm(solution.delta_a), 0.2)
        self.assert_dynamics_hold(inputs, solution)
        trusting_dut, trusting_context = self.make_dut(weight_delta_a=[0.1], weight_delta_f=[1.0])
        self.fix(trusting_dut, trusting_context, inputs)
        trusting = trusting_dut.calc_solution(trusting_context)
        self.assertGreater(trusting.forces_W[:, 2].sum(), self.weight)
        self.assertLess(trusting.forces_W[:, 2].sum(), self.weight + 1.0)
        self.assertLess(trusting.qddot[2], 0.5)
        # The torques that realise it differ from the static stance's.
        static_dut, static_context = self.make_dut()
        standing = self.standing_inputs(height_offset=-0.02)
        standing.body_reference = self.body_state(standing)
        self.fix(static_dut, static_context, standing)
        static = static_dut.calc_solution(static_context)
        self.assertGreater(np.linalg.norm(solution.tau - static.tau), 0.5)

    def test_roll_error_corrects(self):
        """The base rolled +0.15 rad from a level reference: the commanded angular
        acceleration about x is negative and so is the forces' moment about C."""
        roll = 0.15
        inputs = self.standing_inputs(roll=roll)
        params = WholeBodyControllerParams()
        for overrides, min_moment in (
            ({}, 0.3),
            ({"weight_delta_a": [0.1], "weight_delta_f": [1.0]}, 0.0),
        ):
            dut, context = self.make_dut(**overrides)
            self.fix(dut, context, inputs)
            solution = dut.calc_solution(context)
            R_WB = self.rotation(inputs)
            angular_acceleration_W = R_WB @ solution.qddot_cmd[3:6]
            self.assertAlmostEqual(
                angular_acceleration_W[0], -params.kp_body_orientation * roll, delta=1e-6
            )
            p_WC = inputs.base_state[4:7] + R_WB @ self.robot.p_BCom_nominal
            p_WF = self.foot_positions_W(inputs)
            moment = np.sum(np.cross(p_WF - p_WC, solution.forces_W), axis=0)
            static_moment = np.sum(np.cross(p_WF - p_WC, inputs.foot_forces.reshape(4, 3)), axis=0)
            self.assertLess(moment[0] - static_moment[0], -min_moment, overrides)
            self.assertLess(moment[0] - static_moment[0], 0.0)

    # ----- robustness ----------------------------------------------------------------------

    def test_non_finite_inputs_hold_the_command(self):
        """A non-finite input (NaN, or an infinite foot reference) holds the previous
        command and counts a failure per tick; good inputs again compute again. (The swing
        controller's own non-finite inputs: test_swing_controller.py.)"""
        inputs = self.standing_inputs()
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        Simulator(dut, context).Initialize()  # the initialization event: one tick
        for _ in range(3):
            command = self.update(dut, context).copy()
        statistics = dut.statistics_output.Eval(context).copy()
        assert_array_equal(statistics, [4, 0, 0])
        for name, index in (
            ("base_state", 5),
            ("foot_forces", 2),
            ("joint_velocities", 3),
            ("body_reference", 0),
            ("foot_references", 7),
        ):
            good = dut.GetInputPort(name).Eval(context).copy()
            bad = good.copy()
            bad[index] = np.nan if name != "foot_references" else np.inf
            dut.GetInputPort(name).FixValue(context, bad)
            self.assertTrue(dut.calc_solution(context).status.startswith("hold"), name)
            for _ in range(2):
                output = self.update(dut, context)
                self.assertTrue(np.all(np.isfinite(output)), name)
                assert_array_equal(output, command)
            dut.GetInputPort(name).FixValue(context, good)
        assert_array_equal(dut.statistics_output.Eval(context), [14, 10, 0])
        # Good inputs again: computing again, nothing more counted.
        assert_allclose(self.update(dut, context), command, atol=1e-12)
        assert_array_equal(dut.statistics_output.Eval(context), [15, 10, 0])

    def test_qp_failure_falls_back_to_mpc_forces(self):
        rng = np.random.default_rng(5)
        dut, context = self.make_dut()
        dut._qp._solve_clarabel = lambda *args: (None, "forced failure")  # test-only
        inputs = self.random_inputs(rng)
        # Inputs whose closed-form minimum is infeasible, so the QP is solved (and fails).
        self.fix(dut, context, inputs)
        while dut.calc_solution(context).status != "fallback: clarabel: forced failure":
            inputs = self.random_inputs(rng)
            self.fix(dut, context, inputs)
        self.fix(dut, context, inputs)
        solution = dut.calc_solution(context)
        self.assertTrue(solution.status.startswith("fallback"), solution.status)
        assert_array_equal(solution.delta_a, np.zeros(6))
        assert_allclose(solution.forces_W.reshape(12), inputs.foot_forces, atol=1e-12)
        command = self.update(dut, context)
        self.assertTrue(np.all(np.isfinite(command)))
        assert_array_equal(dut.statistics_output.Eval(context), [1, 1, float(solution.saturated)])

    def test_injected_failure_takes_the_fallback_in_its_window(self):
        rng = np.random.default_rng(6)
        dut = WholeBodyController(
            robot=self.robot,
            params=WholeBodyControllerParams(),
            force_limits=ContactForceLimits(),
            failures=[(1.0, 1.5)],
        )
        context = dut.CreateDefaultContext()
        inputs = self.random_inputs(rng)
        self.fix(dut, context, inputs)
        context.SetTime(0.9)
        self.assertTrue(dut.calc_solution(context).ok)
        context.SetTime(1.2)
        solution = dut.calc_solution(context)
        self.assertEqual(solution.status, "fallback: injected")
        assert_array_equal(solution.delta_a, np.zeros(6))
        assert_allclose(solution.forces_W.reshape(12), inputs.foot_forces, atol=1e-12)
        self.assertTrue(np.all(np.isfinite(solution.tau)))
        context.SetTime(1.5)
        self.assertTrue(dut.calc_solution(context).ok)

    def test_torque_saturation_is_counted(self):
        inputs = self.standing_inputs()
        inputs.contact = np.array([1.0, 1.0, 1.0, 0.0])
        inputs.foot_forces = self.static_forces(inputs)
        footholds = inputs.footholds.reshape(4, 3).copy()
        footholds[3] += [0.1, 0.0, 0.0]
        inputs.footholds = footholds.reshape(12)
        inputs.swing_progress[3] = 0.6
        dut, context = self.make_dut(kp_swing=1e5)
        self.fix(dut, context, inputs)
        solution = dut.calc_solution(context)
        self.assertTrue(solution.saturated)
        tau = motor_command.unpack(self.update(dut, context))[4]
        self.assertTrue(np.all(np.abs(tau) <= self.robot.torque_limits))
        self.assertGreater(np.max(np.abs(solution.tau_unclamped) - self.robot.torque_limits), 0.0)
        assert_array_equal(dut.statistics_output.Eval(context), [1, 0, 1])


if __name__ == "__main__":
    unittest.main()
