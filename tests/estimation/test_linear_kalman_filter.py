"""The linear Kalman filter on synthetic, kinematically consistent sensor signals, and the
ground-truth estimator against the plant.

Synthetic signals: a base trajectory (p_WB, v_WB, a_WB, R_WB, w_B) and feet p_WF, v_WF in
W give p_BF = R_WB^T (p_WF - p_WB), joint angles by the leg inverse kinematics, joint rates
from dp_BF/dt = J dq with dp_BF/dt = R_WB^T (v_WF - v_WB) - w_B x p_BF, and the IMU's
specific force R_WB^T (a_WB - g_W). Legs FR, FL, RR, RL; the ground is z = 0.
"""

import unittest

import numpy as np
from numpy.testing import assert_allclose
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from quad_drake.common.timing import timing_summary
from quad_drake.estimation.ground_truth import GroundTruthEstimator
from quad_drake.estimation.linear_kalman_filter import (
    LinearKalmanFilter,
    LinearKalmanFilterParams,
    StartOnMap,
)
from quad_drake.robot.drake_plant import add_robot_to_plant
from quad_drake.robot.leg_kinematics import (
    foot_positions_in_base,
    inverse_kinematics,
    leg_jacobians_in_base,
)
from quad_drake.robot.model import Robot, RobotConfig
from quad_drake.scenario import Scenario

GRAVITY_W = np.array([0.0, 0.0, -9.81])
PERIOD = 0.002
INPUT_NAMES = (
    "imu_orientation",
    "imu_angular_velocity",
    "imu_acceleration",
    "joint_positions",
    "joint_velocities",
    "contact",
    "stance_progress",
)


def _sensor_signals(robot, *, p_WB, v_WB, a_WB, R_WB, w_B, p_WF, v_WF, contact, progress, rng=None):
    """The filter's inputs for one instant (see module docstring); noisy when rng is given.

    R_WB (3x3) and w_B (w_WB in B) give the base's attitude. Noise (standard deviations):
    accelerometer 0.05 m/s^2, gyro 0.005 rad/s, joint angle 1e-3 rad, joint rate 0.05 rad/s.
    """
    p_BF = (p_WF - p_WB) @ R_WB
    q = inverse_kinematics(robot, p_BF)
    assert np.allclose(foot_positions_in_base(robot, q), p_BF, atol=1e-9), "unreachable"
    v_BF = (v_WF - v_WB) @ R_WB - np.cross(w_B, p_BF)
    dq = np.linalg.solve(leg_jacobians_in_base(robot, q), v_BF[:, :, None]).reshape(12)
    accel = R_WB.T @ (a_WB - GRAVITY_W)
    gyro = w_B.copy()
    if rng is not None:
        accel = accel + rng.normal(0.0, 0.05, 3)
        gyro = gyro + rng.normal(0.0, 0.005, 3)
        q = q + rng.normal(0.0, 1e-3, 12)
        dq = dq + rng.normal(0.0, 0.05, 12)
    return {
        "imu_orientation": RotationMatrix(R_WB).ToQuaternion().wxyz(),
        "imu_angular_velocity": gyro,
        "imu_acceleration": accel,
        "joint_positions": q,
        "joint_velocities": dq,
        "contact": np.asarray(contact, dtype=float),
        "stance_progress": np.asarray(progress, dtype=float),
    }


def _standing_signals(robot):
    """Nominal posture, level and still, all feet in mid-stance."""
    return {
        "imu_orientation": np.array([1.0, 0.0, 0.0, 0.0]),
        "imu_angular_velocity": np.zeros(3),
        "imu_acceleration": np.array([0.0, 0.0, 9.81]),
        "joint_positions": robot.nominal_joint_positions.copy(),
        "joint_velocities": np.zeros(12),
        "contact": np.ones(4),
        "stance_progress": np.full(4, 0.5),
    }


class _Harness:
    """The filter alone in a Simulator, its inputs fixed anew before each update."""

    def __init__(self, estimator, signals_at_0):
        self.estimator = estimator
        self.simulator = Simulator(estimator)
        self.context = self.simulator.get_mutable_context()
        self._fix(signals_at_0)
        self.simulator.Initialize()  # runs the initialisation event with the t = 0 inputs

    def _fix(self, signals):
        for name in INPUT_NAMES:
            self.estimator.GetInputPort(name).FixValue(self.context, signals[name])

    def step(self, tick, signals):
        """Runs the update at t = tick * period with `signals`; returns the outputs after it.

        (Simulator::AdvanceTo(t) leaves an update scheduled at t to the next call, so
        advancing half a period past the tick both performs it and stops before the next.)
        """
        self._fix(signals)
        self.simulator.AdvanceTo((tick + 0.5) * PERIOD)
        return self.outputs()

    def outputs(self):
        return {
            name: self.estimator.GetOutputPort(name).Eval(self.context).copy()
            for name in ("base_state", "foot_positions", "covariance_diagonal")
        }


class _TrotMotion:
    """Synthetic trot: FR+RL then FL+RR in stance, 0.15 s each, no double support.

    The base moves at 0.4 m/s in x with a 1 cm, 3.3 Hz vertical oscillation and a 2 deg,
    1.5 Hz roll oscillation, `slope` (rise over run) above the ground z = slope x. Stance
    feet stay on their footholds (the nominal footprint about the base's position at
    mid-stance, on the ground); swing feet go between footholds on a smooth arc 6 cm high.
    """

    SPEED = 0.4
    HEAVE_AMPLITUDE = 0.01
    HEAVE_OMEGA = 2 * np.pi * 3.3
    ROLL_AMPLITUDE = np.radians(2.0)
    ROLL_OMEGA = 2 * np.pi * 1.5
    CYCLE = 0.3
    STANCE = 0.15
    SWING_HEIGHT = 0.06
    LEG_OFFSETS = np.array([0.0, 0.15, 0.15, 0.0])  # FR, FL, RR, RL

    def __init__(self, robot, slope=0.0):
        self.robot = robot
        self.slope = slope
        self.base_height = robot.nominal_base_height

    def base(self, t):
        """(p_WB, v_WB, a_WB, roll, roll rate)."""
        w, h = self.HEAVE_OMEGA, self.HEAVE_AMPLITUDE
        x = self.SPEED * t
        p = np.array([x, 0.0, self.base_height + self.slope * x + h * np.sin(w * t)])
        v = np.array([self.SPEED, 0.0, self.slope * self.SPEED + h * w * np.cos(w * t)])
        a = np.array([0.0, 0.0, -h * w * w * np.sin(w * t)])
        roll = self.ROLL_AMPLITUDE * np.sin(self.ROLL_OMEGA * t)
        roll_rate = self.ROLL_AMPLITUDE * self.ROLL_OMEGA * np.cos(self.ROLL_OMEGA * t)
        return p, v, a, roll, roll_rate

    def _foothold(self, leg, k):
        t_mid = self.LEG_OFFSETS[leg] + self.CYCLE * k + 0.5 * self.STANCE
        nominal = self.robot.nominal_p_BF[leg]
        x = self.SPEED * t_mid + nominal[0]
        return np.array([x, nominal[1], self.slope * x + self.robot.foot_radius])

    def feet(self, t):
        """(p_WF, v_WF, contact, stance progress), per leg."""
        p_WF, v_WF = np.zeros((4, 3)), np.zeros((4, 3))
        contact, progress = np.zeros(4), np.zeros(4)
        for leg in range(4):
            phase = t - self.LEG_OFFSETS[leg]
            k = int(np.floor(phase / self.CYCLE))
            u = phase - k * self.CYCLE
            start = self._foothold(leg, k)
            if u < self.STANCE:
                p_WF[leg] = start
                contact[leg], progress[leg] = 1.0, u / self.STANCE
                continue
            end = self._foothold(leg, k + 1)
            duration = self.CYCLE - self.STANCE
            tau = (u - self.STANCE) / duration
            s = 0.5 * (1 - np.cos(np.pi * tau))
            ds = 0.5 * np.pi * np.sin(np.pi * tau) / duration
            p_WF[leg] = start + s * (end - start)
            v_WF[leg] = ds * (end - start)
            p_WF[leg, 2] += self.SWING_HEIGHT * np.sin(np.pi * tau) ** 2
            v_WF[leg, 2] += self.SWING_HEIGHT * np.pi * np.sin(2 * np.pi * tau) / duration
        return p_WF, v_WF, contact, progress

    def signals(self, t, rng):
        p_WB, v_WB, a_WB, roll, roll_rate = self.base(t)
        p_WF, v_WF, contact, progress = self.feet(t)
        R_WB = RollPitchYaw(roll, 0.0, 0.0).ToRotationMatrix().matrix()
        w_B = np.array([roll_rate, 0.0, 0.0])  # about x only: w_B = w_W
        return _sensor_signals(
            self.robot,
            p_WB=p_WB,
            v_WB=v_WB,
            a_WB=a_WB,
            R_WB=R_WB,
            w_B=w_B,
            p_WF=p_WF,
            v_WF=v_WF,
            contact=contact,
            progress=progress,
            rng=rng,
        )


class TestLinearKalmanFilter(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.robot = Robot(RobotConfig("a1"))

    def _make(
        self,
        *,
        rolling_feet=False,
        initial_x=0.0,
        initial_y=0.0,
        initial_ground_height=0.0,
        **overrides,
    ):
        # The synthetic feet are points: a planted one does not roll.
        return LinearKalmanFilter(
            robot=self.robot,
            params=LinearKalmanFilterParams(**overrides),
            start=StartOnMap(x=initial_x, y=initial_y, ground_height=initial_ground_height),
            rolling_feet=rolling_feet,
        )

    def test_ports(self):
        """Port names and sizes, and the system's name."""
        estimator = self._make()
        self.assertEqual(estimator.get_name(), "state_estimator")
        inputs = {
            estimator.get_input_port(i).get_name(): estimator.get_input_port(i).size()
            for i in range(estimator.num_input_ports())
        }
        self.assertEqual(
            inputs,
            {
                "imu_orientation": 4,
                "imu_angular_velocity": 3,
                "imu_acceleration": 3,
                "joint_positions": 12,
                "joint_velocities": 12,
                "contact": 4,
                "stance_progress": 4,
            },
        )
        outputs = {
            estimator.get_output_port(i).get_name(): estimator.get_output_port(i).size()
            for i in range(estimator.num_output_ports())
        }
        self.assertEqual(
            outputs, {"base_state": 13, "foot_positions": 12, "covariance_diagonal": 18}
        )
        for name in outputs:  # views of the discrete state: no feedthrough from the inputs
            for name_in in inputs:
                self.assertFalse(
                    estimator.HasDirectFeedthrough(
                        estimator.GetInputPort(name_in).get_index(),
                        estimator.GetOutputPort(name).get_index(),
                    )
                )

    def test_invalid_params(self):
        for key, value in (
            ("measurement_noise_foot_height", float("nan")),
            ("process_noise_velocity", -1.0),
            ("measurement_noise_foot_height", 0.0),
            ("trust_window", 0.7),
            ("trust_window", -0.1),
        ):
            with self.assertRaisesRegex(ValueError, f"controller.kalman.{key}:"):
                LinearKalmanFilterParams(**{key: value}).validate()

    def test_static_stance(self):
        """Standing still and level for 1 s: the base stays at the kinematic height, at rest."""
        robot = self.robot
        estimator = self._make(initial_x=0.3, initial_y=-0.2, initial_ground_height=0.05)
        simulator = Simulator(estimator)
        context = simulator.get_mutable_context()
        for name, value in _standing_signals(robot).items():
            estimator.GetInputPort(name).FixValue(context, value)
        simulator.AdvanceTo(1.0)
        self.assertGreater(timing_summary()["state_estimator"]["count"], 400)

        # Initialisation puts the lowest foot's sphere on the ground (z = 0.05 here).
        p_BF = foot_positions_in_base(robot, robot.nominal_joint_positions)
        expected_z = 0.05 + robot.foot_radius - p_BF[:, 2].min()
        self.assertAlmostEqual(expected_z, 0.05 + robot.nominal_base_height, places=9)
        base_state = estimator.GetOutputPort("base_state").Eval(context)
        assert_allclose(base_state[0:4], [1, 0, 0, 0])
        assert_allclose(base_state[4:7], [0.3, -0.2, expected_z], atol=1e-3)
        assert_allclose(base_state[7:10], np.zeros(3), atol=1e-9)
        assert_allclose(base_state[10:13], np.zeros(3), atol=1e-3)
        feet = estimator.GetOutputPort("foot_positions").Eval(context).reshape(4, 3)
        assert_allclose(feet, base_state[4:7] + p_BF, atol=1e-3)
        covariance = estimator.GetOutputPort("covariance_diagonal").Eval(context)
        self.assertTrue(np.all(covariance > 0))
        self.assertLess(covariance[2], 1e-4)  # height is observed: its variance stays small

    def test_constant_velocity(self):
        """Base at 0.5 m/s along its heading (yaw 0.5 rad) over four planted feet: velocity
        to 0.5 +- 0.02 m/s, position to 1 cm after 1 s."""
        robot = self.robot
        R_WB = RollPitchYaw(0.0, 0.0, 0.5).ToRotationMatrix().matrix()
        p_WB_0 = np.array([0.0, 0.0, robot.nominal_base_height])
        # Feet 25 cm ahead of the nominal footprint, so the base passes over them.
        p_WF = p_WB_0 + (robot.nominal_p_BF + [0.25, 0.0, 0.0]) @ R_WB.T
        velocity = R_WB @ [0.5, 0.0, 0.0]

        def signals(t):
            return _sensor_signals(
                robot,
                p_WB=p_WB_0 + velocity * t,
                v_WB=velocity,
                a_WB=np.zeros(3),
                R_WB=R_WB,
                w_B=np.zeros(3),
                p_WF=p_WF,
                v_WF=np.zeros((4, 3)),
                contact=np.ones(4),
                progress=np.full(4, 0.5),
            )

        harness = _Harness(self._make(), signals(0.0))
        num_ticks = int(round(1.0 / PERIOD))
        for tick in range(1, num_ticks + 1):
            outputs = harness.step(tick, signals(tick * PERIOD))
        base_state = outputs["base_state"]
        assert_allclose(base_state[10:13], velocity, atol=0.02)
        p_WB_true = p_WB_0 + velocity * num_ticks * PERIOD
        self.assertLess(np.linalg.norm(base_state[4:7] - p_WB_true), 0.01)
        assert_allclose(outputs["foot_positions"].reshape(4, 3), p_WF, atol=0.01)

    def _trot_errors(self, motion):
        """Runs 3 s of `motion` with sensor noise; RMS velocity and height errors, last 2 s."""
        rng = np.random.default_rng(20130917)
        signals = motion.signals(0.0, rng)
        p_WF, *_ = motion.feet(0.0)
        estimator = self._make(initial_ground_height=p_WF[:, 2].min() - self.robot.foot_radius)
        harness = _Harness(estimator, signals)
        num_ticks = int(round(3.0 / PERIOD))
        velocity_errors, height_errors, feet_errors = [], [], []
        for tick in range(1, num_ticks + 1):
            t = tick * PERIOD
            outputs = harness.step(tick, motion.signals(t, rng))
            if t < 1.0:
                continue
            p_WB, v_WB, _, roll, roll_rate = motion.base(t)
            base_state = outputs["base_state"]
            velocity_errors.append(base_state[10:13] - v_WB)
            height_errors.append(base_state[6] - p_WB[2])
            assert_allclose(base_state[7:10], [roll_rate, 0, 0], atol=0.03)
            p_WF, _, contact, _ = motion.feet(t)
            feet = outputs["foot_positions"].reshape(4, 3)
            feet_errors.append(np.linalg.norm(feet - p_WF, axis=1)[contact > 0.5])
        # Stance feet are where they are planted, to within leg-odometry drift.
        self.assertLess(np.max(np.concatenate(feet_errors)), 0.05)
        velocity_rms = np.sqrt(np.mean(np.sum(np.square(velocity_errors), axis=1)))
        height_rms = np.sqrt(np.mean(np.square(height_errors)))
        return velocity_rms, height_rms

    def test_synthetic_trot(self):
        """A noisy synthetic trot, 3 s: velocity RMS <= 0.05 m/s, height RMS <= 1 cm (last 2 s).

        The issue's acceptance is on a logged closed-loop trot; this is its synthetic
        stand-in with realistic sensor noise and the swing legs' kinematics in the inputs.
        """
        velocity_rms, height_rms = self._trot_errors(_TrotMotion(self.robot))
        self.assertLessEqual(velocity_rms, 0.05)
        self.assertLessEqual(height_rms, 0.01)

    def test_synthetic_trot_up_a_ramp(self):
        """The same trot up a 10 % ramp (12 cm of climb): the foot heights are not assumed
        flat but held from touchdown, so the height still tracks to 1 cm RMS."""
        velocity_rms, height_rms = self._trot_errors(_TrotMotion(self.robot, slope=0.1))
        self.assertLessEqual(velocity_rms, 0.05)
        self.assertLessEqual(height_rms, 0.01)

    def test_turning_and_rocking_in_place(self):
        """Yawing at 0.6 rad/s and rolling +-0.15 rad at 1 Hz over planted feet: the base
        stays put (the attitude, the gyro term of the stance-velocity measurement and the
        gravity compensation are all used the right way round)."""
        robot = self.robot
        yaw_rate, yaw_middle = 0.6, 1.0
        roll_amplitude, roll_omega = 0.15, 2 * np.pi
        p_WB = np.array([0.2, -0.1, robot.nominal_base_height])
        R_W_middle = RollPitchYaw(0.0, 0.0, yaw_middle).ToRotationMatrix().matrix()
        p_WF = p_WB + robot.nominal_p_BF @ R_W_middle.T

        def signals(t):
            yaw = yaw_middle + yaw_rate * (t - 0.5)
            roll = roll_amplitude * np.sin(roll_omega * t)
            roll_rate = roll_amplitude * roll_omega * np.cos(roll_omega * t)
            R_yaw = RollPitchYaw(0.0, 0.0, yaw).ToRotationMatrix().matrix()
            R_roll = RollPitchYaw(roll, 0.0, 0.0).ToRotationMatrix().matrix()
            # R_WB = R_yaw R_roll: w_B = R_roll^T [0, 0, yaw rate] + [roll rate, 0, 0].
            w_B = R_roll.T @ [0.0, 0.0, yaw_rate] + [roll_rate, 0.0, 0.0]
            return _sensor_signals(
                robot,
                p_WB=p_WB,
                v_WB=np.zeros(3),
                a_WB=np.zeros(3),
                R_WB=R_yaw @ R_roll,
                w_B=w_B,
                p_WF=p_WF,
                v_WF=np.zeros((4, 3)),
                contact=np.ones(4),
                progress=np.full(4, 0.5),
            )

        harness = _Harness(self._make(initial_x=0.2, initial_y=-0.1), signals(0.0))
        num_ticks = int(round(1.0 / PERIOD))
        for tick in range(1, num_ticks + 1):
            current = signals(tick * PERIOD)
            outputs = harness.step(tick, current)
            base_state = outputs["base_state"]
            assert_allclose(base_state[10:13], np.zeros(3), atol=0.02)
        self.assertLess(np.linalg.norm(base_state[4:7] - p_WB), 0.01)
        R_WB = RotationMatrix(Quaternion(current["imu_orientation"])).matrix()
        assert_allclose(base_state[0:4], current["imu_orientation"], atol=1e-12)
        assert_allclose(base_state[7:10], R_WB @ current["imu_angular_velocity"], atol=1e-12)
        assert_allclose(outputs["foot_positions"].reshape(4, 3), p_WF, atol=0.01)

    def test_nan_input_keeps_state(self):
        """A NaN in any input skips the update: the outputs stay finite and unchanged."""
        signals = _standing_signals(self.robot)
        signals["imu_acceleration"] = np.array([0.1, 0.0, 9.81])  # so the state moves
        harness = _Harness(self._make(), signals)
        for tick in range(1, 51):
            before = harness.step(tick, signals)
        tick = 50
        for name in INPUT_NAMES:
            bad = {key: value.copy() for key, value in signals.items()}
            bad[name][1] = np.nan
            for _ in range(5):
                tick += 1
                after = harness.step(tick, bad)
                for output, value in after.items():
                    self.assertTrue(np.all(np.isfinite(value)), (name, output))
                    assert_allclose(
                        value, before[output], rtol=0, atol=0, err_msg=f"{name} -> {output}"
                    )
        # Valid inputs again: the filter resumes.
        tick += 1
        resumed = harness.step(tick, signals)
        self.assertGreater(resumed["base_state"][10], before["base_state"][10])

    def test_nan_at_start_defers_initialisation(self):
        """NaN inputs at t = 0: finite default outputs, initialised at the first valid update."""
        robot = self.robot
        signals = _standing_signals(robot)
        bad = {key: value.copy() for key, value in signals.items()}
        bad["joint_positions"][:] = np.nan
        harness = _Harness(self._make(initial_ground_height=0.1), bad)
        for value in harness.outputs().values():
            self.assertTrue(np.all(np.isfinite(value)))
        outputs = harness.step(1, signals)
        self.assertAlmostEqual(outputs["base_state"][6], 0.1 + robot.nominal_base_height, places=9)


class TestGroundTruthEstimator(unittest.TestCase):
    def test_matches_plant(self):
        """Ground-truth outputs equal the plant's frame queries at a random state."""
        robot = Robot(RobotConfig("a1"))
        plant, scene_graph = AddMultibodyPlant(Scenario().plant_config, DiagramBuilder())
        instance = add_robot_to_plant(plant, scene_graph, robot, friction=0.8)
        plant.Finalize()
        estimator = GroundTruthEstimator(plant=plant, model_instance=instance, robot=robot)
        self.assertEqual(estimator.get_name(), "state_estimator_ground_truth")

        rng = np.random.default_rng(7)
        plant_context = plant.CreateDefaultContext()
        base = plant.GetBodyByName(robot.floating_body_name, instance)
        quaternion = rng.normal(size=4)
        plant.SetFreeBodyPose(
            plant_context,
            base,
            RigidTransform(
                Quaternion(quaternion / np.linalg.norm(quaternion)), rng.uniform(-1, 1, 3)
            ),
        )
        q_joints = rng.uniform(robot.joint_lower_limits, robot.joint_upper_limits)
        for name, value in zip(robot.joint_names, q_joints):
            plant.GetJointByName(name, instance).set_angle(plant_context, value)
        plant.SetVelocities(plant_context, rng.normal(size=plant.num_velocities()))

        context = estimator.CreateDefaultContext()
        estimator.GetInputPort("plant_state").FixValue(
            context, plant.GetPositionsAndVelocities(plant_context)
        )
        base_state = estimator.GetOutputPort("base_state").Eval(context)
        X_WB = plant.EvalBodyPoseInWorld(plant_context, base)
        V_WB = plant.EvalBodySpatialVelocityInWorld(plant_context, base)
        assert_allclose(
            RotationMatrix(Quaternion(base_state[0:4])).matrix(),
            X_WB.rotation().matrix(),
            atol=1e-12,
        )
        assert_allclose(base_state[4:7], X_WB.translation(), atol=1e-12)
        assert_allclose(base_state[7:10], V_WB.rotational(), atol=1e-12)
        assert_allclose(base_state[10:13], V_WB.translational(), atol=1e-12)

        feet = estimator.GetOutputPort("foot_positions").Eval(context).reshape(4, 3)
        for leg, frame_name in enumerate(robot.foot_frame_names):
            p_WF = (
                plant.GetFrameByName(frame_name, instance)
                .CalcPoseInWorld(plant_context)
                .translation()
            )
            assert_allclose(feet[leg], p_WF, atol=1e-12)
        # And the project's own kinematics agree (the foot frame is the sphere centre).
        p_BF = foot_positions_in_base(robot, q_joints)
        assert_allclose(feet, X_WB.translation() + p_BF @ X_WB.rotation().matrix().T, atol=1e-9)
        assert_allclose(estimator.GetOutputPort("covariance_diagonal").Eval(context), np.zeros(18))


if __name__ == "__main__":
    unittest.main()
