"""Drake and Pinocchio describe the same rigid-body dynamics for each robot.

The plant comes from quad_drake.robot.drake_plant and the Pinocchio model from
quad_drake.robot.model; quad_drake.robot.index_maps converts between their coordinates.
Drake's floating-base velocity is [w_WB in W, v_WB in W], Pinocchio's is
[v_WB in B, w_WB in B], so with T = velocity_map(q_drake) we have v_drake = T v_pin.
"""

import unittest

import numpy as np
import pinocchio as pin
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from quad_drake.robot.drake_plant import add_robot_to_plant
from quad_drake.robot.index_maps import IndexMaps
from quad_drake.robot.model import Robot, RobotConfig
from quad_drake.scenario import Scenario

NUM_SAMPLES = 5
TOLERANCE = 1e-9


def assert_close(actual, desired, err_msg=""):
    """Agreement to TOLERANCE, scaled by the magnitude of the expected values."""
    desired = np.asarray(desired)
    scale = max(1.0, float(np.max(np.abs(desired))))
    np.testing.assert_allclose(actual, desired, rtol=0, atol=TOLERANCE * scale, err_msg=err_msg)


class _DynamicsAgreementCases:
    """Test cases shared by the per-robot TestCase classes below (not collected alone)."""

    robot_name = None
    seed = None

    @classmethod
    def setUpClass(cls):
        cls.robot = Robot(RobotConfig(cls.robot_name))
        config = Scenario().plant_config
        cls.plant, scene_graph = AddMultibodyPlant(config, DiagramBuilder())
        cls.instance = add_robot_to_plant(cls.plant, scene_graph, cls.robot, friction=0.8)
        cls.plant.Finalize()
        cls.dut = IndexMaps(robot=cls.robot, plant=cls.plant, model_instance=cls.instance)
        cls.samples = cls._random_states(np.random.default_rng(cls.seed))

    @classmethod
    def _random_states(cls, rng):
        """NUM_SAMPLES Drake (q, v): random base pose, joints within limits, velocities."""
        robot, dut = cls.robot, cls.dut
        samples = []
        for _ in range(NUM_SAMPLES):
            quaternion_wxyz = rng.normal(size=4)
            quaternion_wxyz /= np.linalg.norm(quaternion_wxyz)
            q = np.zeros(dut.nq)
            q[dut.drake_q_base : dut.drake_q_base + 4] = quaternion_wxyz
            q[dut.drake_q_base + 4 : dut.drake_q_base + 7] = rng.uniform(-1.0, 1.0, size=3)
            q[dut.drake_q_joints] = rng.uniform(robot.joint_lower_limits, robot.joint_upper_limits)
            v = np.zeros(dut.nv)
            v[dut.drake_v_base : dut.drake_v_base + 6] = rng.normal(size=6)
            v[dut.drake_v_joints] = rng.normal(scale=3.0, size=12)
            samples.append((q, v))
        return samples

    def _contexts(self):
        """Yields (Drake context, Drake q, v, Pinocchio q, v, Pinocchio data) per sample."""
        model = self.robot.pinocchio_model
        for q, v in self.samples:
            context = self.plant.CreateDefaultContext()
            self.plant.SetPositions(context, q)
            self.plant.SetVelocities(context, v)
            q_pin, v_pin = self.dut.drake_to_pinocchio(q, v)
            yield context, q, v, q_pin, v_pin, model.createData()

    def test_total_mass(self):
        """Drake's plant and Pinocchio's model carry the same total mass."""
        context = self.plant.CreateDefaultContext()
        drake_mass = self.plant.CalcTotalMass(context, [self.instance])
        self.assertGreater(drake_mass, 1.0)
        assert_close(self.robot.mass, drake_mass)
        assert_close(pin.computeTotalMass(self.robot.pinocchio_model), drake_mass)

    def test_state_round_trip(self):
        """pinocchio_to_drake inverts drake_to_pinocchio, and v_drake = T v_pin."""
        for q, v in self.samples:
            q_pin, v_pin = self.dut.drake_to_pinocchio(q, v)
            self.assertEqual(q_pin.shape, (self.robot.pinocchio_model.nq,))
            self.assertEqual(v_pin.shape, (self.robot.pinocchio_model.nv,))
            q_back, v_back = self.dut.pinocchio_to_drake(q_pin, v_pin)
            np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-14)
            np.testing.assert_allclose(v_back, v, rtol=0, atol=1e-14)
            T = self.dut.velocity_map(q)
            np.testing.assert_allclose(T @ v_pin, v, rtol=0, atol=1e-14)

    def test_mass_matrix(self):
        """M_pin == T^T M_drake T (the kinetic energy is the same in both coordinates)."""
        model = self.robot.pinocchio_model
        for context, q, _, q_pin, _, data in self._contexts():
            M_drake = self.plant.CalcMassMatrix(context)
            M_pin = pin.crba(model, data, q_pin)
            M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T  # crba fills the upper triangle
            T = self.dut.velocity_map(q)
            assert_close(M_pin, T.T @ M_drake @ T)

    def test_bias_terms(self):
        """nle_pin == T^T (C_drake - tau_g_drake + M_drake k).

        Pinocchio: M_pin a + nle_pin = tau_pin. Drake: M vdot + C - tau_g = tau. The
        generalized forces map as tau_pin = T^T tau (same power) and accelerations as
        vdot = T a + Tdot v_pin, where Tdot v_pin = k is zero in the angular rows
        (d/dt R_WB w_B = R_WB wdot_B since w_B x w_B = 0) and R_WB (w_B x v_B) in the
        linear rows (d/dt R_WB v_B = R_WB (w_B x v_B + vdot_B)).
        """
        model = self.robot.pinocchio_model
        start = self.dut.drake_v_base
        for context, q, _, q_pin, v_pin, data in self._contexts():
            C_drake = self.plant.CalcBiasTerm(context) - self.plant.CalcGravityGeneralizedForces(
                context
            )
            M_drake = self.plant.CalcMassMatrix(context)
            R_WB = pin.Quaternion(q_pin[3:7]).toRotationMatrix()
            v_B, w_B = v_pin[0:3], v_pin[3:6]
            k = np.zeros(self.dut.nv)
            k[start + 3 : start + 6] = R_WB @ np.cross(w_B, v_B)
            T = self.dut.velocity_map(q)
            nle_pin = pin.nonLinearEffects(model, data, q_pin, v_pin)
            assert_close(nle_pin, T.T @ (C_drake + M_drake @ k))

    def test_bias_terms_static_is_gravity(self):
        """At zero velocity both bias terms reduce to the same gravity forces."""
        model = self.robot.pinocchio_model
        for context, q, _, q_pin, _, data in self._contexts():
            self.plant.SetVelocities(context, np.zeros(self.dut.nv))
            tau_g_drake = self.plant.CalcGravityGeneralizedForces(context)
            g_pin = pin.computeGeneralizedGravity(model, data, q_pin)
            T = self.dut.velocity_map(q)
            assert_close(g_pin, -T.T @ tau_g_drake)
            # The base's linear rows carry the weight (m g expressed in B).
            self.assertAlmostEqual(
                np.linalg.norm(g_pin[0:3]), self.robot.mass * 9.81, delta=0.01 * self.robot.mass
            )

    def test_foot_poses_in_world(self):
        """Drake's and Pinocchio's foot frames have the same pose in the world."""
        model = self.robot.pinocchio_model
        world = self.plant.world_frame()
        for context, _, _, q_pin, _, data in self._contexts():
            pin.framesForwardKinematics(model, data, q_pin)
            for name in self.robot.foot_frame_names:
                X_WF_drake = self.plant.GetFrameByName(name, self.instance).CalcPose(context, world)
                X_WF_pin = data.oMf[model.getFrameId(name)]
                assert_close(X_WF_pin.translation, X_WF_drake.translation(), err_msg=name)
                assert_close(X_WF_pin.rotation, X_WF_drake.rotation().matrix(), err_msg=name)

    def test_foot_translational_jacobians(self):
        """J_pin (LOCAL_WORLD_ALIGNED, linear rows) == J_drake (kV, in W) @ T."""
        model = self.robot.pinocchio_model
        world = self.plant.world_frame()
        for context, q, v, q_pin, v_pin, data in self._contexts():
            T = self.dut.velocity_map(q)
            for name in self.robot.foot_frame_names:
                J_drake = self.plant.CalcJacobianTranslationalVelocity(
                    context,
                    JacobianWrtVariable.kV,
                    self.plant.GetFrameByName(name, self.instance),
                    np.zeros(3),
                    world,
                    world,
                )
                J_pin = pin.computeFrameJacobian(
                    model, data, q_pin, model.getFrameId(name), pin.LOCAL_WORLD_ALIGNED
                )[:3]
                assert_close(J_pin, J_drake @ T, err_msg=name)
                # Both give the same foot velocity for the same motion.
                assert_close(J_pin @ v_pin, J_drake @ v, err_msg=name)


class TestDynamicsAgreementA1(_DynamicsAgreementCases, unittest.TestCase):
    robot_name = "a1"
    seed = 1


class TestDynamicsAgreementGo1(_DynamicsAgreementCases, unittest.TestCase):
    robot_name = "go1"
    seed = 2


class TestDynamicsAgreementGo2(_DynamicsAgreementCases, unittest.TestCase):
    robot_name = "go2"
    seed = 3
