"""The foot contact detector (paper 3.4): thresholds with hysteresis and debounce on the foot
force, and the momentum-observer mode on Pinocchio-simulated signals.

The detector is stepped on its own with a Simulator: the inputs of tick k are fixed, then
AdvanceTo((k + 1/2) * period) runs the update at k * period (and no other: stopping half a
period away from any event time keeps floating-point rounding of the event times from
moving an update across a stop), so the outputs read then are tick k's.
Legs FR, FL, RR, RL.
"""

import dataclasses
import unittest

import numpy as np
import numpy.testing as npt
import pinocchio
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator

from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.common.timing import timing_summary
from quad_drake.estimation.contact_detector import ContactDetector, ContactDetectorParams
from quad_drake.robot.model import Robot, RobotConfig

PERIOD = 0.002
INPUT_NAMES = ("foot_forces", "joint_positions", "joint_velocities", "joint_torques", "base_state")


def _params(**changes):
    return dataclasses.replace(ContactDetectorParams(), **changes)


def _run(dut, forces):
    """Steps `dut` through the rows of `forces` (ticks x 4); (contact, filtered) per tick."""
    forces = np.asarray(forces, dtype=float)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    dut.foot_forces_input.FixValue(context, forces[0])
    simulator.Initialize()
    contact, filtered = [], []
    for tick, row in enumerate(forces):
        dut.foot_forces_input.FixValue(context, row)
        simulator.AdvanceTo((tick + 0.5) * PERIOD)
        contact.append(dut.contact_output.Eval(context).copy())
        filtered.append(dut.contact_force_filtered_output.Eval(context).copy())
    return np.array(contact), np.array(filtered)


def _transitions(signal) -> int:
    return int(np.count_nonzero(np.diff(signal, axis=0)))


class TestContactDetectorParams(unittest.TestCase):
    def test_defaults_validate(self):
        params = ContactDetectorParams()
        params.validate()
        self.assertEqual(params.mode, "force")
        self.assertLess(params.off_threshold, params.on_threshold)

    def test_yaml(self):
        params = yaml_load_typed(
            schema=ContactDetectorParams,
            data="mode: momentum\non_threshold: 30.0\ndebounce_off_ticks: 3\n",
            defaults=ContactDetectorParams(),
        )
        self.assertEqual(params.mode, "momentum")
        self.assertEqual(params.on_threshold, 30.0)
        self.assertEqual(params.debounce_off_ticks, 3)
        self.assertEqual(params.off_threshold, ContactDetectorParams().off_threshold)
        params.validate()

    def test_validate_names_the_key(self):
        cases = [
            ("mode", dict(mode="pressure")),
            ("on_threshold", dict(on_threshold=0.0)),
            ("on_threshold", dict(on_threshold=float("nan"))),
            ("off_threshold", dict(off_threshold=-1.0)),
            ("off_threshold", dict(off_threshold=25.0)),  # not below on_threshold
            ("off_threshold", dict(off_threshold=30.0)),
            ("debounce_on_ticks", dict(debounce_on_ticks=0)),
            ("debounce_on_ticks", dict(debounce_on_ticks=1.5)),
            ("debounce_off_ticks", dict(debounce_off_ticks=0)),
            ("debounce_off_ticks", dict(debounce_off_ticks=True)),
            ("observer_gain", dict(observer_gain=0.0)),
        ]
        for key, changes in cases:
            with self.subTest(key=key, changes=changes):
                with self.assertRaisesRegex(ValueError, rf"^controller\.contact\.{key}: "):
                    _params(**changes).validate()

    def test_observer_gain_is_bounded_by_the_period(self):
        with self.assertRaisesRegex(ValueError, r"^controller\.contact\.observer_gain: "):
            ContactDetector(robot=None, params=_params(observer_gain=600.0), period=PERIOD)

    def test_constructor_validates(self):
        with self.assertRaisesRegex(ValueError, r"^controller\.contact\.off_threshold: "):
            ContactDetector(robot=None, params=_params(off_threshold=40.0))


class TestContactDetectorForce(unittest.TestCase):
    def test_ports(self):
        dut = ContactDetector(robot=None, params=ContactDetectorParams())
        self.assertEqual(dut.get_name(), "contact_detector")
        self.assertEqual(dut.num_input_ports(), len(INPUT_NAMES))
        sizes = {
            "foot_forces": 4,
            "joint_positions": 12,
            "joint_velocities": 12,
            "joint_torques": 12,
            "base_state": 13,
        }
        for name, size in sizes.items():
            self.assertEqual(dut.GetInputPort(name).size(), size, name)
        self.assertIs(dut.GetInputPort("foot_forces"), dut.foot_forces_input)
        self.assertEqual(dut.num_output_ports(), 2)
        self.assertIs(dut.GetOutputPort("contact"), dut.contact_output)
        self.assertIs(
            dut.GetOutputPort("contact_force_filtered"), dut.contact_force_filtered_output
        )
        self.assertEqual(dut.contact_output.size(), 4)
        self.assertEqual(dut.contact_force_filtered_output.size(), 4)
        # State-derived outputs: no feedthrough, so no algebraic loop through the controller.
        self.assertFalse(dut.HasAnyDirectFeedthrough())

    def test_initialization_and_unit_values(self):
        dut = ContactDetector(robot=None, params=ContactDetectorParams())
        context = dut.CreateDefaultContext()
        dut.foot_forces_input.FixValue(context, [0.0, 30.0, 24.9, 25.0])
        simulator = Simulator(dut, context)
        simulator.Initialize()
        npt.assert_array_equal(dut.contact_output.Eval(context), [0, 1, 0, 1])
        npt.assert_array_equal(
            dut.contact_force_filtered_output.Eval(context), [0.0, 30.0, 24.9, 25.0]
        )

    def test_ramp_hysteresis(self):
        """Up then down, 0.5 N per tick, each leg scaled differently: on at the first tick
        with f >= on_threshold, held between the thresholds, off at the first with
        f <= off_threshold."""
        params = _params(debounce_on_ticks=1, debounce_off_ticks=1)
        dut = ContactDetector(robot=None, params=params)
        ramp = np.concatenate([np.arange(0.0, 50.0, 0.5), np.arange(50.0, -0.1, -0.5)])
        forces = np.outer(ramp, [1.0, 0.8, 1.3, 0.6])
        contact, filtered = _run(dut, forces)
        npt.assert_array_equal(filtered, forces)  # no filter by default
        peak = int(np.argmax(ramp))
        for leg in range(4):
            f = forces[:, leg]
            expected_on = int(np.flatnonzero(f >= params.on_threshold)[0])
            expected_off = peak + int(np.flatnonzero(f[peak:] <= params.off_threshold)[0])
            expected = np.zeros(len(f))
            expected[expected_on:expected_off] = 1.0
            npt.assert_array_equal(contact[:, leg], expected, err_msg=f"leg {leg}")
            self.assertEqual(_transitions(contact[:, leg]), 2)
            # Hysteresis: still on while falling through on_threshold down to off_threshold.
            between = (
                (np.arange(len(f)) > peak) & (f < params.on_threshold) & (f > params.off_threshold)
            )
            self.assertTrue(np.any(between))
            npt.assert_array_equal(contact[between, leg], 1.0)

    def test_noise_does_not_chatter(self):
        """A slow ramp up and down with seeded noise (sigma 2 N): a single threshold would
        chatter at the crossings, the detector switches once each way."""
        rng = np.random.default_rng(7)
        params = ContactDetectorParams()
        ramp = np.concatenate([np.linspace(0.0, 45.0, 400), np.linspace(45.0, 0.0, 400)])
        forces = np.clip(ramp[:, None] + rng.normal(0.0, 2.0, (len(ramp), 4)), 0.0, None)
        contact, _ = _run(ContactDetector(robot=None, params=params), forces)
        naive = forces >= params.on_threshold
        for leg in range(4):
            self.assertGreater(_transitions(naive[:, leg]), 4, "the noise is too small")
            self.assertEqual(_transitions(contact[:, leg]), 2, f"leg {leg}")
            self.assertEqual(contact[0, leg], 0.0)
            self.assertEqual(contact[399, leg], 1.0)
            self.assertEqual(contact[-1, leg], 0.0)

    def test_hovering_at_on_threshold_switches_once(self):
        rng = np.random.default_rng(11)
        params = ContactDetectorParams()
        forces = params.on_threshold + rng.normal(0.0, 3.0, (500, 4))
        forces[0] = 0.0  # starts off
        contact, _ = _run(ContactDetector(robot=None, params=params), forces)
        for leg in range(4):
            self.assertEqual(_transitions(contact[:, leg]), 1, f"leg {leg}")
            self.assertEqual(contact[-1, leg], 1.0)

    def test_debounce(self):
        params = _params(debounce_on_ticks=3, debounce_off_ticks=2)
        high, mid, low = 40.0, 15.0, 0.0
        # FR: spikes of 1 and 2 ticks (ignored), then 3 ticks (on at the third).
        # FL: an interrupted run above on_threshold restarts the count.
        # RR: on, then a 1-tick dropout (ignored), then 2 ticks below (off at the second).
        # RL: always above (on from the initial reading, no debounce at start).
        sequences = [
            [low, high, low, high, high, low, high, high, high, high, high, high],
            [low, high, high, mid, high, high, mid, high, high, high, high, high],
            [low, high, high, high, high, low, high, high, low, low, high, high],
            [high] * 12,
        ]
        expected = np.array(
            [
                [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1],
                [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1],
                [0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0],
                [1] * 12,
            ],
            dtype=float,
        )
        contact, _ = _run(ContactDetector(robot=None, params=params), np.array(sequences).T)
        npt.assert_array_equal(contact.T, expected)

    def test_state_lives_in_the_context(self):
        dut = ContactDetector(robot=None, params=ContactDetectorParams())
        first = _run(dut, np.full((5, 4), 40.0))[0]
        second = _run(dut, np.zeros((5, 4)))[0]
        npt.assert_array_equal(first, 1.0)
        npt.assert_array_equal(second, 0.0)
        context = dut.CreateDefaultContext()
        dut.foot_forces_input.FixValue(context, np.full(4, 40.0))
        state = context.get_discrete_state()
        next_state = dut.EvalUniquePeriodicDiscreteUpdate(context)
        npt.assert_array_equal(next_state.get_vector(0).get_value(), 1.0)
        npt.assert_array_equal(state.get_vector(0).get_value(), 0.0)  # context untouched
        self.assertIn("contact_detector", timing_summary())


class TestContactDetectorMomentum(unittest.TestCase):
    """The observer against Pinocchio's own dynamics: static equilibrium and a simulated
    motion with known foot forces."""

    @classmethod
    def setUpClass(cls):
        cls.robot = Robot(RobotConfig(name="a1"))

    def _inputs(self, context, dut, q, v, tau):
        """Fixes the observer's inputs from Pinocchio (q, v) and joint torques."""
        robot = self.robot
        q_rows, v_rows = robot.pinocchio_q_joints, robot.pinocchio_v_joints
        quaternion_wxyz = np.array([q[6], *q[3:6]])
        R_WB = rotation_from_quaternion(quaternion_wxyz)
        base = np.concatenate([quaternion_wxyz, q[0:3], R_WB @ v[3:6], R_WB @ v[0:3]])
        dut.base_state_input.FixValue(context, base)
        dut.joint_positions_input.FixValue(context, q[q_rows])
        dut.joint_velocities_input.FixValue(context, v[v_rows])
        dut.joint_torques_input.FixValue(context, tau)

    def _joint_torques_for(self, dut, q, feet_forces_W):
        """Joint torques (project order) balancing gravity and the given foot forces (4x3 in
        W, on the foot) at rest: tau = g - J^T f on the joint rows."""
        model = self.robot.pinocchio_model
        data = model.createData()
        v_rows = self.robot.pinocchio_v_joints
        gravity = pinocchio.computeGeneralizedGravity(model, data, q)
        jacobians = dut.foot_point_jacobians(q)
        external = sum(J.T @ f for J, f in zip(jacobians, feet_forces_W))
        return (gravity - external)[v_rows]

    def test_foot_point_jacobians(self):
        """J_C^T f equals the generalized force of the wrench [d x f, f] at the foot centre,
        d = -foot_radius z_W (the sphere's lowest point), for any force f."""
        dut = ContactDetector(robot=self.robot, params=_params(mode="momentum"))
        model = self.robot.pinocchio_model
        data = model.createData()
        rng = np.random.default_rng(5)
        q = self.robot.pinocchio_q(
            self.robot.nominal_joint_positions + rng.normal(0, 0.2, 12),
            p_WB=(0.1, 0.2, 0.3),
            quaternion_xyzw=np.array([0.1, 0.2, -0.1, 0.97])
            / np.linalg.norm([0.1, 0.2, -0.1, 0.97]),
        )
        jacobians = dut.foot_point_jacobians(q)
        pinocchio.computeJointJacobians(model, data, q)
        pinocchio.updateFramePlacements(model, data)
        d = np.array([0.0, 0.0, -self.robot.foot_radius])
        for leg, name in enumerate(self.robot.foot_frame_names):
            J6 = pinocchio.getFrameJacobian(
                model, data, model.getFrameId(name), pinocchio.LOCAL_WORLD_ALIGNED
            )
            for _ in range(3):
                f = rng.normal(0.0, 30.0, 3)
                npt.assert_allclose(
                    jacobians[leg].T @ f,
                    J6.T @ np.concatenate([f, np.cross(d, f)]),
                    atol=1e-12,
                    err_msg=name,
                )

    def test_static_equilibrium(self):
        """At rest the estimate is exact from the first tick and stays so."""
        params = _params(mode="momentum")
        dut = ContactDetector(robot=self.robot, params=params)
        rng = np.random.default_rng(3)
        q = self.robot.pinocchio_q(
            self.robot.nominal_joint_positions + rng.normal(0, 0.1, 12),
            p_WB=(0.3, -0.2, 0.31),
            quaternion_xyzw=np.array([0.05, -0.08, 0.3, 0.95])
            / np.linalg.norm([0.05, -0.08, 0.3, 0.95]),
        )
        feet_forces_W = np.array(
            [[3.0, -2.0, 60.0], [0.0, 0.0, 0.0], [-4.0, 1.0, 45.0], [0.0, 0.0, 5.0]]
        )
        tau = self._joint_torques_for(dut, q, feet_forces_W)
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        self._inputs(context, dut, q, np.zeros(18), tau)
        simulator.Initialize()
        npt.assert_array_equal(dut.contact_output.Eval(context), 0.0)  # not started yet
        for tick in range(20):
            simulator.AdvanceTo((tick + 0.5) * PERIOD)
            npt.assert_allclose(
                dut.contact_force_filtered_output.Eval(context), feet_forces_W[:, 2], atol=1e-6
            )
            npt.assert_array_equal(dut.contact_output.Eval(context), [1, 0, 1, 0])

    def test_momentum_mode_needs_no_foot_sensor(self):
        dut = ContactDetector(robot=self.robot, params=_params(mode="momentum"))
        q = self.robot.pinocchio_q(self.robot.nominal_joint_positions, p_WB=(0, 0, 0.3))
        tau = self._joint_torques_for(dut, q, np.zeros((4, 3)))
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        self._inputs(context, dut, q, np.zeros(18), tau)  # foot_forces unconnected
        simulator.AdvanceTo(0.01)
        npt.assert_allclose(dut.contact_force_filtered_output.Eval(context), 0.0, atol=1e-6)
        npt.assert_array_equal(dut.contact_output.Eval(context), 0.0)

    def test_simulated_motion(self):
        """Pinocchio forward dynamics (0.1 ms steps) of the free-floating robot with joint PD
        torques held per tick and smooth vertical foot-force pulses (FR and RL; FL none, RR
        a constant push): after the start-up transient the estimate follows the true force
        through the observer's first-order lag, and the contact flags follow the pulses."""
        robot = self.robot
        params = _params(mode="momentum")
        dut = ContactDetector(robot=robot, params=params)
        model = robot.pinocchio_model
        data = model.createData()
        q_rows, v_rows = robot.pinocchio_q_joints, robot.pinocchio_v_joints
        nominal = robot.nominal_joint_positions

        def vertical_forces(t):
            def pulse(start, length, height):
                inside = (t >= start) & (t <= start + length)
                return height * np.where(
                    inside, 0.5 - 0.5 * np.cos(2 * np.pi * (t - start) / length), 0.0
                )

            return np.array([pulse(0.10, 0.20, 60.0), 0.0, 30.0, pulse(0.20, 0.16, 50.0)])

        q = robot.pinocchio_q(nominal, p_WB=(0.0, 0.0, 0.5))
        v = np.zeros(model.nv)
        substeps, dt = 20, PERIOD / 20
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        gain = params.observer_gain
        ticks = 200
        estimate, reference, contact, true_force = [], [], [], []
        residual = None
        external_mean = np.zeros(12)
        tau = np.zeros(12)
        peak_joint_rate = 0.0
        for tick in range(ticks):
            t = tick * PERIOD
            # The torque sampled at tick k is the one held over the interval ending there.
            self._inputs(context, dut, q, v, tau)
            if tick == 0:
                simulator.Initialize()
            simulator.AdvanceTo(t + 0.5 * PERIOD)
            estimate.append(dut.contact_force_filtered_output.Eval(context).copy())
            contact.append(dut.contact_output.Eval(context).copy())
            true_force.append(vertical_forces(t))
            # The observer's ideal response to the true external joint torques J^T f
            # (their mean over the interval ending at t): r_k = (1 - K dt) r_{k-1} + K dt
            # tau_ext, started at the true value; read as foot forces with J(q_k).
            jacobians = dut.foot_point_jacobians(q)
            if residual is None:
                residual = np.concatenate(
                    [
                        J[2, v_rows[3 * leg : 3 * leg + 3]] * f
                        for leg, (J, f) in enumerate(zip(jacobians, vertical_forces(t)))
                    ]
                )
            else:
                residual = (1 - gain * PERIOD) * residual + gain * PERIOD * external_mean
            reference.append(
                [
                    np.linalg.solve(
                        J[:, v_rows[3 * leg : 3 * leg + 3]].T, residual[3 * leg : 3 * leg + 3]
                    )[2]
                    for leg, J in enumerate(jacobians)
                ]
            )
            # Advance the "world" over the next tick.
            target = nominal + 0.4 * np.sin(2 * np.pi * 4.0 * t + np.arange(12))
            tau = 40.0 * (target - q[q_rows]) - 1.0 * v[v_rows]
            external_mean = np.zeros(12)
            for step in range(substeps):
                f_z = vertical_forces(t + (step + 0.5) * dt)
                jacobians = dut.foot_point_jacobians(q)
                external = sum(J[2] * f for J, f in zip(jacobians, f_z))
                external_mean += external[v_rows] / substeps
                generalized = external.copy()
                generalized[v_rows] += tau
                M = pinocchio.crba(model, data, q)
                M = np.triu(M) + np.triu(M, 1).T
                a = np.linalg.solve(M, generalized - pinocchio.nonLinearEffects(model, data, q, v))
                v = v + dt * a
                q = pinocchio.integrate(model, q, v * dt)
                peak_joint_rate = max(peak_joint_rate, float(np.max(np.abs(v[v_rows]))))
        estimate, reference = np.array(estimate), np.array(reference)
        contact, true_force = np.array(contact), np.array(true_force)
        # The motion is not gentle (so C^T v matters).
        self.assertGreater(peak_joint_rate, 5.0)
        settled = slice(25, None)  # 50 ms = 5 time constants after the start-up transient
        npt.assert_allclose(estimate[settled], reference[settled], atol=0.2)
        # Contact follows the pulses (with the lag and the hysteresis).
        npt.assert_array_equal(contact[settled, 1], 0.0)
        npt.assert_array_equal(contact[settled, 2], 1.0)
        for leg in (0, 3):
            self.assertEqual(_transitions(contact[settled, leg]), 2, f"leg {leg}")
            on = np.flatnonzero(contact[:, leg])
            self.assertGreaterEqual(reference[on[0], leg] + 1.0, params.on_threshold)
            self.assertGreater(true_force[on[0], leg], params.on_threshold)


if __name__ == "__main__":
    unittest.main()
