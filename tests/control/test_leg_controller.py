"""MIT's leg control (control/leg_controller.py) on given foot references, checked against
Drake: swing legs a Cartesian impedance towards the references, stance legs -J^T f, every
leg its own links' gravity torque.

Legs FR, FL, RR, RL; world frame W; joint vectors in project order. foot_references (36) =
[p_ref (12), v_ref (12), a_ref (12)] (the swing controller's output); foot_forces (12): the
MPC's ground reaction forces on the robot.
"""

import unittest

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable

from quad_drake.control import motor_command
from quad_drake.control.leg_controller import LegController, LegControllerParams
from quad_drake.robot.leg_kinematics import foot_positions_in_base
from tests.a1_plant import a1_plant

INPUT_SIZES = {
    "base_state": 13,
    "joint_positions": 12,
    "joint_velocities": 12,
    "contact": 4,
    "foot_references": 36,
    "foot_forces": 12,
}
STANCE = np.array([1.0, 0.0, 0.0, 1.0])  # FR and RR in stance, FL and RL in swing


class TestLegController(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fixture = a1_plant()
        cls.robot, cls.plant, cls.instance = fixture.robot, fixture.plant, fixture.instance
        cls.maps, cls.plant_context, cls.feet = fixture.maps, fixture.plant_context, fixture.feet

    def inputs(self):
        """A moving, tilted robot with its joints off nominal (no input at rest or
        aligned), swing references off the swing feet, forces on every leg (the swing
        legs' to be ignored): a dict of port values."""
        robot = self.robot
        base = np.concatenate(
            [
                RollPitchYaw(0.1, -0.05, 0.3).ToQuaternion().wxyz(),
                [0.2, -0.1, robot.nominal_base_height],
                [0.3, -0.2, 0.1],
                [0.4, 0.1, -0.05],
            ]
        )
        joints = robot.nominal_joint_positions + np.linspace(-0.1, 0.1, 12)
        joint_velocities = np.linspace(1.5, -1.0, 12)
        p_WF, v_WF, _ = self.drake_feet(base, joints, joint_velocities)
        p_ref = p_WF + [
            [0.01, 0.02, -0.01],
            [0.03, -0.01, 0.04],
            [-0.02, 0.01, 0.05],
            [0.02, 0.0, -0.03],
        ]
        v_ref = v_WF + [[0.2, 0.0, 0.1], [0.5, -0.1, 0.3], [-0.2, 0.1, 0.4], [0.0, 0.3, 0.1]]
        a_ref = np.full((4, 3), 3.0)
        forces = np.array(
            [[5.0, -3.0, 60.0], [4.0, 2.0, 50.0], [-6.0, 1.0, 55.0], [2.0, 3.0, 65.0]]
        )
        return {
            "base_state": base,
            "joint_positions": joints,
            "joint_velocities": joint_velocities,
            "contact": STANCE,
            "foot_references": np.concatenate(
                [p_ref.reshape(12), v_ref.reshape(12), a_ref.reshape(12)]
            ),
            "foot_forces": forces.reshape(12),
        }

    def drake_feet(self, base, joints, joint_velocities):
        """Drake's feet: p_WF, v_WF (4x3) and the 3 x 3 world Jacobians of each foot with
        respect to its own leg's joint rates; the joints' gravity generalized forces."""
        maps, plant, context = self.maps, self.plant, self.plant_context
        q = np.zeros(maps.nq)
        q[maps.drake_q_base : maps.drake_q_base + 7] = base[0:7]
        q[maps.drake_q_joints] = joints
        v = np.zeros(maps.nv)
        v[maps.drake_v_base : maps.drake_v_base + 6] = base[7:13]
        v[maps.drake_v_joints] = joint_velocities
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        world = plant.world_frame()
        p_WF = np.array(
            [
                plant.CalcPointsPositions(context, foot, np.zeros(3), world).reshape(3)
                for foot in self.feet
            ]
        )
        J = [
            plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, foot, np.zeros(3), world, world
            )
            for foot in self.feet
        ]
        v_WF = np.array([J[leg] @ v for leg in range(4)])
        J_legs = [J[leg][:, maps.drake_v_joints[3 * leg : 3 * leg + 3]] for leg in range(4)]
        tau_g = plant.CalcGravityGeneralizedForces(context)[maps.drake_v_joints]
        return p_WF, v_WF, (J_legs, tau_g)

    def make_dut(self):
        dut = LegController(robot=self.robot, params=LegControllerParams())
        return dut, dut.CreateDefaultContext()

    def test_params(self):
        """A bad value, NaN or infinity is refused naming its key (controller.legs.<key>)."""
        LegControllerParams().validate()
        for key, value in (("kp_swing", -1.0), ("kd_swing", np.nan), ("kd_joint_stance", np.inf)):
            with self.assertRaisesRegex(ValueError, rf"controller\.legs\.{key}"):
                LegControllerParams(**{key: value}).validate()

    def test_ports(self):
        dut, _ = self.make_dut()
        self.assertEqual(dut.get_name(), "leg_controller")
        self.assertEqual(
            {
                dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
                for i in range(dut.num_input_ports())
            },
            INPUT_SIZES,
        )
        self.assertEqual(
            {
                dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
                for i in range(dut.num_output_ports())
            },
            {"motor_command": 60},
        )

    def test_follows_the_foot_references(self):
        """Feed-forward torques: a swing leg's J^T R_BW (Kp (p_ref - p) + Kd (v_ref - v)),
        a stance leg's -J^T R_BW f (its reference ignored, and a swing leg's force), each
        plus the leg's gravity torque (all from Drake; J^T R_BW is the world Jacobian's
        transpose). Joint targets: a swing leg's put its foot on the reference, with the
        swing gains; a stance leg's are where it is, no stiffness, stance damping."""
        params = LegControllerParams()
        inputs = self.inputs()
        dut, context = self.make_dut()
        for name, value in inputs.items():
            dut.GetInputPort(name).FixValue(context, value)
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
        q_des, v_des, kp, kd, tau = motor_command.unpack(dut.motor_command_output.Eval(context))
        base, joints = inputs["base_state"], inputs["joint_positions"]
        p_WF, v_WF, (J_legs, tau_g) = self.drake_feet(base, joints, inputs["joint_velocities"])
        p_ref, v_ref, _ = inputs["foot_references"].reshape(3, 4, 3)
        forces = inputs["foot_forces"].reshape(4, 3)
        for leg in range(4):
            if STANCE[leg]:
                force_W = -forces[leg]
            else:
                force_W = params.kp_swing * (p_ref[leg] - p_WF[leg]) + params.kd_swing * (
                    v_ref[leg] - v_WF[leg]
                )
            joints_of_leg = slice(3 * leg, 3 * leg + 3)
            self.assertGreater(np.linalg.norm(J_legs[leg].T @ force_W), 1.0)
            assert_allclose(
                tau[joints_of_leg],
                J_legs[leg].T @ force_W - tau_g[joints_of_leg],
                atol=1e-9,
                err_msg=f"leg {leg}",
            )
        # Joint targets and gains.
        stance_joints = np.repeat(STANCE > 0.5, 3)
        assert_array_equal(q_des[stance_joints], joints[stance_joints])
        assert_array_equal(v_des[stance_joints], 0.0)
        R_WB = RotationMatrix(RollPitchYaw(0.1, -0.05, 0.3)).matrix()
        p_WF_des = base[4:7] + foot_positions_in_base(self.robot, q_des) @ R_WB.T
        assert_allclose(p_WF_des[[1, 2]], p_ref[[1, 2]], atol=1e-9)
        assert_array_equal(kp, np.where(stance_joints, 0.0, params.kp_joint_swing))
        assert_array_equal(
            kd, np.where(stance_joints, params.kd_joint_stance, params.kd_joint_swing)
        )

    def test_non_finite_references_hold_the_command(self):
        """A tick whose command would not be finite (here a NaN reference) keeps the
        previous command: the motors never see NaN."""
        inputs = self.inputs()
        dut, context = self.make_dut()
        for name, value in inputs.items():
            dut.GetInputPort(name).FixValue(context, value)
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
        command = dut.motor_command_output.Eval(context).copy()
        bad = inputs["foot_references"].copy()
        bad[4] = np.nan
        dut.GetInputPort("foot_references").FixValue(context, bad)
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
        np.testing.assert_array_equal(dut.motor_command_output.Eval(context), command)


if __name__ == "__main__":
    unittest.main()
