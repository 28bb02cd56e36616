"""The swing controller (control/swing_controller.py): the swing feet's references, the
lift-off latch, the stumble restart and the reach-down, with the feet checked against Drake.

Legs FR, FL, RR, RL; world frame W; joint vectors in project order. foot_references (36) =
[p_ref (12), v_ref (12), a_ref (12)]; the latch (20) = [lift-off points (4x3), swing start
progresses (4), lift-off heights (4)].
"""

import dataclasses
import unittest

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal, assert_array_less
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator

from quad_drake.common.config_loading import load_typed
from quad_drake.control.swing_controller import (
    MAX_LIFT_FRACTION,
    REACHING,
    STUB_BACKOFF,
    SwingController,
    SwingParams,
    plan_swing,
)
from quad_drake.control.swing_trajectory import reach_down, swing_reference
from tests.a1_plant import a1_plant, random_base_state

INPUT_SIZES = {
    "base_state": 13,
    "joint_positions": 12,
    "joint_velocities": 12,
    "contact": 4,
    "swing_progress": 4,
    "swing_duration": 4,
    "footholds": 12,
}
OPTIONAL_INPUT_SIZES = {"swing_heights": 4, "swing_lift_fractions": 4}
DURATION = 0.15  # [s] the swings' duration


@dataclasses.dataclass
class Inputs:
    """The swing controller's required inputs (see module docstring)."""

    base_state: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    contact: np.ndarray
    swing_progress: np.ndarray
    swing_duration: np.ndarray
    footholds: np.ndarray


class TestSwingController(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fixture = a1_plant()
        cls.robot, cls.plant, cls.instance = fixture.robot, fixture.plant, fixture.instance
        cls.maps, cls.plant_context, cls.feet = fixture.maps, fixture.plant_context, fixture.feet

    # ----- helpers -------------------------------------------------------------------------

    def make_dut(self, **overrides):
        dut = SwingController(robot=self.robot, params=SwingParams(**overrides))
        return dut, dut.CreateDefaultContext()

    @staticmethod
    def fix(dut, context, inputs: Inputs):
        for name in INPUT_SIZES:
            dut.GetInputPort(name).FixValue(context, getattr(inputs, name))

    @staticmethod
    def update(dut, context):
        """One periodic tick, applied to the context."""
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))

    @staticmethod
    def state(context) -> np.ndarray:
        """All of the context's discrete state (latch, previous contact, reference)."""
        values = context.get_discrete_state()
        return np.concatenate(
            [values.get_vector(i).CopyToVector() for i in range(values.num_groups())]
        )

    @staticmethod
    def references(dut, context):
        """foot_references as (p_ref, v_ref, a_ref), each 4x3."""
        return dut.foot_references_output.Eval(context).reshape(3, 4, 3)

    def drake_feet(self, inputs: Inputs):
        """The feet's positions and velocities (4x3 each, W) from Drake's plant."""
        maps = self.maps
        q = np.zeros(maps.nq)
        q[maps.drake_q_base : maps.drake_q_base + 7] = inputs.base_state[0:7]
        q[maps.drake_q_joints] = inputs.joint_positions
        v = np.zeros(maps.nv)
        v[maps.drake_v_base : maps.drake_v_base + 6] = inputs.base_state[7:13]
        v[maps.drake_v_joints] = inputs.joint_velocities
        plant, context, world = self.plant, self.plant_context, self.plant.world_frame()
        plant.SetPositions(context, self.instance, q)
        plant.SetVelocities(context, self.instance, v)
        v_all = plant.GetVelocities(context)
        p_WF = np.array(
            [
                plant.CalcPointsPositions(context, foot, np.zeros(3), world).reshape(3)
                for foot in self.feet
            ]
        )
        v_WF = np.array(
            [
                plant.CalcJacobianTranslationalVelocity(
                    context, JacobianWrtVariable.kV, foot, np.zeros(3), world, world
                )
                @ v_all
                for foot in self.feet
            ]
        )
        return p_WF, v_WF

    def standing_inputs(self) -> Inputs:
        """The A1 at its nominal stance, at rest, all legs in stance, footholds under the
        nominal feet."""
        robot = self.robot
        p_WB = np.array([0.0, 0.0, robot.nominal_base_height])
        return Inputs(
            base_state=np.concatenate([[1.0, 0, 0, 0], p_WB, np.zeros(6)]),
            joint_positions=robot.nominal_joint_positions.copy(),
            joint_velocities=np.zeros(12),
            contact=np.ones(4),
            swing_progress=np.zeros(4),
            swing_duration=np.full(4, DURATION),
            footholds=(robot.nominal_p_BF + p_WB).reshape(12),
        )

    def diagonal_swing_inputs(self, *, progress: float):
        """Standing inputs with FL and RR in swing at `progress`, their footholds 6 cm
        ahead of the feet: (inputs, feet p_WF0 4x3, footholds 4x3)."""
        inputs = self.standing_inputs()
        inputs.contact = np.array([1.0, 0.0, 0.0, 1.0])
        inputs.swing_progress = np.array([0.0, progress, progress, 0.0])
        p_WF0, _ = self.drake_feet(inputs)
        footholds = p_WF0.copy()
        footholds[[1, 2], 0] += 0.06
        inputs.footholds = footholds.reshape(12)
        return inputs, p_WF0, footholds

    def random_inputs(self, rng) -> Inputs:
        """Random attitude (within 0.3 rad), position, velocities, joints near nominal, a
        random contact pattern, swing phases and footholds near the feet."""
        robot = self.robot
        base = random_base_state(rng, robot)
        inputs = Inputs(
            base_state=base,
            joint_positions=robot.nominal_joint_positions + rng.uniform(-0.25, 0.25, 12),
            joint_velocities=rng.normal(scale=2.0, size=12),
            contact=(rng.uniform(size=4) < 0.5).astype(float),
            swing_progress=rng.uniform(size=4),
            swing_duration=rng.uniform(0.1, 0.3, 4),
            footholds=np.zeros(12),
        )
        p_WF, _ = self.drake_feet(inputs)
        inputs.footholds = (p_WF + rng.uniform(-0.08, 0.08, (4, 3))).reshape(12)
        return inputs

    # ----- parameters and ports ------------------------------------------------------------

    def test_params(self):
        """The keys load from YAML; a bad value, NaN or infinity is refused naming its key
        (controller.swing.<key>), by validate() and by the constructor."""
        SwingParams().validate()
        params = load_typed(
            schema=SwingParams, data="height: 0.1\nlift_fraction: 0.2\nstub_distance: 0.05\n"
        )
        self.assertEqual(
            (params.height, params.lift_fraction, params.stub_distance), (0.1, 0.2, 0.05)
        )
        for key, value in (
            ("height", 0.0),
            ("height", np.nan),
            ("touchdown_depth", -0.01),
            ("touchdown_depth", 0.08),
            ("touchdown_depth", np.inf),
            ("lift_fraction", 0.5),
            ("lift_fraction", np.nan),
            ("reach_speed", -0.1),
            ("reach_speed", np.nan),
            ("stub_distance", -0.01),
            ("stub_distance", np.nan),
            ("stub_distance", np.inf),
        ):
            with self.assertRaisesRegex(ValueError, rf"controller\.swing\.{key}"):
                SwingParams(**{key: value}).validate()
        with self.assertRaisesRegex(ValueError, r"controller\.swing\.height"):
            SwingController(robot=self.robot, params=SwingParams(height=np.nan))

    def test_ports(self):
        dut, _ = self.make_dut()
        self.assertEqual(dut.get_name(), "swing_controller")
        self.assertEqual(
            {
                dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
                for i in range(dut.num_input_ports())
            },
            {**INPUT_SIZES, **OPTIONAL_INPUT_SIZES},
        )
        self.assertEqual(
            {
                dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
                for i in range(dut.num_output_ports())
            },
            {"foot_references": 36, "swing_reference": 12},
        )

    # ----- kinematics ----------------------------------------------------------------------

    def test_feet_agree_with_drake(self):
        """The feet the controller plans from (Pinocchio, on the estimated state) are
        Drake's foot frames: positions and velocities, in random states."""
        rng = np.random.default_rng(4)
        dut, context = self.make_dut()
        for _ in range(5):
            inputs = self.random_inputs(rng)
            self.fix(dut, context, inputs)
            plan = dut.calc_plan(context)
            self.assertTrue(plan.ok)
            p_WF, v_WF = self.drake_feet(inputs)
            assert_allclose(plan.p_WF, p_WF, atol=1e-9)
            assert_allclose(plan.v_WF, v_WF, atol=1e-9)

    def test_stance_reference_is_the_foot_at_rest(self):
        """A stance leg's reference is its own foot (Drake's), at rest, whatever its
        foothold and progress; the swing_reference state holds it after a tick."""
        inputs, _, _ = self.diagonal_swing_inputs(progress=0.3)
        inputs.base_state[7:13] = [0.2, -0.1, 0.3, 0.4, 0.1, -0.2]  # the feet move
        inputs.joint_velocities = np.linspace(-1.0, 1.0, 12)
        footholds = inputs.footholds.reshape(4, 3).copy()
        footholds[[0, 3]] += [0.1, 0.05, 0.02]
        inputs.footholds = footholds.reshape(12)
        inputs.swing_progress[[0, 3]] = 0.5
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        p_WF, v_WF = self.drake_feet(inputs)
        self.assertGreater(np.linalg.norm(v_WF[[0, 3]]), 0.1)
        p_ref, v_ref, a_ref = self.references(dut, context)
        assert_allclose(p_ref[[0, 3]], p_WF[[0, 3]], atol=1e-9)
        assert_array_equal(v_ref[[0, 3]], 0.0)
        assert_array_equal(a_ref[[0, 3]], 0.0)
        self.update(dut, context)
        assert_allclose(
            dut.swing_reference_output.Eval(context).reshape(4, 3)[[0, 3]], p_WF[[0, 3]], atol=1e-9
        )

    # ----- swing references and the lift-off latch -----------------------------------------

    def test_swing_references_and_liftoff_latch(self):
        """A swing leg follows the swing profile (control/swing_trajectory.py) from where its
        foot lifted off to its foothold lowered by touchdown_depth, apex `height` above; the
        swing_reference state is this tick's p_ref. calc_plan leaves the context as it is.
        The lift-off points stay latched while the legs swing and the robot moves (stance
        legs' follow their feet)."""
        params = SwingParams()
        inputs, p_WF0, footholds = self.diagonal_swing_inputs(progress=0.1)
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        expected = swing_reference(
            p_WF0,
            footholds - [0.0, 0.0, params.touchdown_depth],
            params.height,
            inputs.swing_progress,
            inputs.swing_duration,
        )
        references = self.references(dut, context)
        for reference, value in zip(references, expected):
            assert_allclose(reference[[1, 2]], value[[1, 2]], atol=1e-12)
        for leg in (1, 2):
            self.assertGreater(np.linalg.norm(references[0][leg] - p_WF0[leg]), 0.005)
        before = self.state(context)
        plan = dut.calc_plan(context)
        assert_array_equal(self.state(context), before)
        assert_allclose(plan.latch[:12].reshape(4, 3), p_WF0, atol=1e-12)
        assert_array_equal(plan.latch[12:16], 0.0)
        assert_allclose(plan.latch[16:20], p_WF0[:, 2], atol=1e-12)
        self.update(dut, context)
        assert_allclose(
            dut.swing_reference_output.Eval(context).reshape(4, 3)[[1, 2]],
            expected[0][[1, 2]],
            atol=1e-12,
        )
        # The robot moves 5 cm ahead (joints unchanged, so every foot does).
        inputs.base_state[4] += 0.05
        self.fix(dut, context, inputs)
        plan = dut.calc_plan(context)
        liftoff = plan.latch[:12].reshape(4, 3)
        assert_allclose(liftoff[[1, 2]], p_WF0[[1, 2]], atol=1e-12)
        assert_allclose(liftoff[[0, 3]], p_WF0[[0, 3]] + [0.05, 0, 0], atol=1e-12)
        assert_allclose(plan.p_ref[[1, 2]], expected[0][[1, 2]], atol=1e-12)

    def test_plan_swing_is_the_systems_math(self):
        """SwingController.calc_plan is plan_swing on the feet, the state and the inputs
        (unconnected swing heights and lift fractions: the parameters')."""
        params = SwingParams(height=0.1, lift_fraction=0.1)
        inputs, _, _ = self.diagonal_swing_inputs(progress=0.4)
        dut, context = self.make_dut(height=0.1, lift_fraction=0.1)
        self.fix(dut, context, inputs)
        latch = context.get_discrete_state(0).CopyToVector()
        system_plan = dut.calc_plan(context)
        plan = plan_swing(
            params=params,
            p_WF=system_plan.p_WF,
            v_WF=system_plan.v_WF,
            stance=inputs.contact > 0.5,
            was_stance=np.ones(4, dtype=bool),
            latch_previous=latch,
            progress=inputs.swing_progress,
            duration=inputs.swing_duration,
            footholds=inputs.footholds,
            swing_heights=np.full(4, params.height),
            lift_fractions=np.full(4, params.lift_fraction),
        )
        for name in ("p_ref", "v_ref", "a_ref", "latch"):
            assert_allclose(
                getattr(system_plan, name), getattr(plan, name), atol=1e-12, err_msg=name
            )

    def test_swing_heights_from_the_footstep_planner(self):
        """swing_heights: a leg's apex is its height above the higher end of its swing; a
        height <= 0, or the port unconnected, is params.height."""
        params = SwingParams()
        inputs, p_WF0, footholds = self.diagonal_swing_inputs(progress=0.5)
        footholds[2, 2] += 0.05  # RR steps up 5 cm
        inputs.footholds = footholds.reshape(12)
        targets = footholds - [0.0, 0.0, params.touchdown_depth]
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        unconnected = self.references(dut, context)[0].copy()
        assert_allclose(
            unconnected[[1, 2], 2],
            np.maximum(p_WF0[[1, 2], 2], targets[[1, 2], 2]) + params.height,
            atol=1e-12,
        )
        dut.swing_heights_input.FixValue(context, [-1.0, 0.0, -1.0, -1.0])
        assert_allclose(self.references(dut, context)[0], unconnected, atol=1e-15)
        heights = np.array([0.3, 0.12, 0.03, 0.3])  # (stance legs': unused)
        dut.swing_heights_input.FixValue(context, heights)
        for progress in (0.25, 0.5, 0.8):
            inputs.swing_progress[[1, 2]] = progress
            self.fix(dut, context, inputs)
            expected = swing_reference(
                p_WF0, targets, heights, inputs.swing_progress, inputs.swing_duration
            )
            references = self.references(dut, context)
            for reference, value in zip(references, expected):
                assert_allclose(reference[[1, 2]], value[[1, 2]], atol=1e-12)
            assert_allclose(references[0][[0, 3]], p_WF0[[0, 3]], atol=1e-12)
            if progress == 0.5:
                assert_allclose(
                    references[0][[1, 2], 2],
                    np.maximum(p_WF0[[1, 2], 2], targets[[1, 2], 2]) + heights[[1, 2]],
                    atol=1e-12,
                )

    def test_lift_fractions_from_the_footstep_planner(self):
        """swing_lift_fractions: a leg's foot moves only vertically for that fraction of its
        swing (bounded to MAX_LIFT_FRACTION); < 0, or the port unconnected, is
        params.lift_fraction."""
        params = SwingParams(lift_fraction=0.1)
        inputs, p_WF0, footholds = self.diagonal_swing_inputs(progress=0.2)
        targets = footholds - [0.0, 0.0, params.touchdown_depth]
        dut, context = self.make_dut(lift_fraction=0.1)
        self.fix(dut, context, inputs)
        unconnected = self.references(dut, context)[0].copy()
        assert_array_less(p_WF0[[1, 2], 0] + 1e-4, unconnected[[1, 2], 0])  # moving ahead
        dut.swing_lift_fractions_input.FixValue(context, [-1.0, -1.0, -0.5, -1.0])
        assert_allclose(self.references(dut, context)[0], unconnected, atol=1e-15)
        dut.swing_lift_fractions_input.FixValue(context, [0.0, 0.3, 0.9, 0.0])
        for progress in (0.2, 0.4, 0.7):
            inputs.swing_progress[[1, 2]] = progress
            self.fix(dut, context, inputs)
            references = self.references(dut, context)
            for leg, fraction in ((1, 0.3), (2, MAX_LIFT_FRACTION)):
                expected = swing_reference(
                    p_WF0,
                    targets,
                    params.height,
                    inputs.swing_progress,
                    inputs.swing_duration,
                    lift_fraction=fraction,
                )
                for reference, value in zip(references, expected):
                    assert_allclose(reference[leg], value[leg], atol=1e-12)
                if progress < fraction:  # lifting: straight up over the lift-off point
                    assert_allclose(references[0][leg, :2], p_WF0[leg, :2], atol=1e-12)
                    assert_allclose(references[1][leg, :2], 0.0, atol=1e-12)
                    self.assertGreater(references[0][leg, 2], p_WF0[leg, 2] + 0.005)

    # ----- reflexes ------------------------------------------------------------------------

    def test_reach_down(self):
        """A leg the gait has in stance that senses no contact (swing, progress 1) moves its
        foot straight down at reach_speed, over the point where the reach began (its xy
        held there while the foot drifts)."""
        params = SwingParams(reach_speed=0.5)
        inputs, p_WF0, _ = self.diagonal_swing_inputs(progress=1.0)
        dut, context = self.make_dut(reach_speed=0.5)
        self.fix(dut, context, inputs)
        p_ref, v_ref, a_ref = self.references(dut, context)
        expected = reach_down(p_WF0, params.reach_speed)
        for reference, value in zip((p_ref, v_ref, a_ref), expected):
            assert_allclose(reference[[1, 2]], value[[1, 2]], atol=1e-12)
        assert_allclose(v_ref[[1, 2]], [[0.0, 0.0, -0.5]] * 2, atol=1e-15)
        plan = dut.calc_plan(context)
        assert_allclose(plan.latch[:12].reshape(4, 3)[[1, 2]], p_WF0[[1, 2]], atol=1e-12)
        assert_array_equal(plan.latch[[13, 14]], [REACHING, REACHING])
        self.update(dut, context)
        # The body (and so every foot) drifts 2 cm sideways while the legs reach.
        inputs.base_state[5] += 0.02
        self.fix(dut, context, inputs)
        p_ref, v_ref, _ = self.references(dut, context)
        assert_allclose(p_ref[[1, 2], :2], p_WF0[[1, 2], :2], atol=1e-12)
        assert_allclose(p_ref[[1, 2], 2], p_WF0[[1, 2], 2] - 0.1 * params.reach_speed, atol=1e-12)
        assert_allclose(v_ref[[1, 2]], [[0.0, 0.0, -0.5]] * 2, atol=1e-15)
        assert_allclose(p_ref[[0, 3]], p_WF0[[0, 3]] + [0.0, 0.02, 0.0], atol=1e-12)

    def test_swing_after_a_reach_starts_from_the_foot(self):
        """A foot that unloads a tick before its lift-off reaches down for that tick
        (planned stance, no contact: swing progress 1); the swing that follows starts from
        where the foot is and rises, as any swing does, instead of keeping the reach's
        latched start (which held its reference on the foothold)."""
        params = SwingParams()
        inputs, p_WF0, footholds = self.diagonal_swing_inputs(progress=1.0)
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        self.update(dut, context)
        reach = dut.swing_reference_output.Eval(context).reshape(4, 3)
        assert_array_less(reach[[1, 2], 2], p_WF0[[1, 2], 2])  # reaching down
        inputs.swing_progress = np.array([0.0, 0.2, 0.2, 0.0])
        self.fix(dut, context, inputs)
        self.update(dut, context)
        p_ref, _, _ = swing_reference(
            p_WF0,
            footholds - [0.0, 0.0, params.touchdown_depth],
            params.height,
            inputs.swing_progress,
            inputs.swing_duration,
        )
        swing = dut.swing_reference_output.Eval(context).reshape(4, 3)
        assert_allclose(swing[[1, 2]], p_ref[[1, 2]], atol=1e-9)
        assert_array_less(p_WF0[[1, 2], 2] + 0.01, swing[[1, 2], 2])

    def test_stumble_reflex_restarts_a_blocked_swing(self):
        """stub_distance: a swing foot held back (here: still at its lift-off) while its
        reference runs 5 cm or more ahead restarts its swing from where it is, backed off
        STUB_BACKOFF, rising first; only until the descent begins (progress 1 -
        RISE_FRACTION)."""
        for progress, restarts in ((0.3, True), (0.45, True), (0.55, False), (0.8, False)):
            inputs, p_WF0, footholds = self.diagonal_swing_inputs(progress=0.0)
            dut, context = self.make_dut(stub_distance=0.05)
            self.fix(dut, context, inputs)
            self.update(dut, context)  # latches the lift-off points
            footholds[[1, 2], 0] += 0.20
            inputs.footholds = footholds.reshape(12)
            inputs.swing_progress = np.array([0.0, progress, progress, 0.0])
            self.fix(dut, context, inputs)
            plan = dut.calc_plan(context)
            self.assertTrue(plan.ok)
            liftoff, swing_start = plan.latch[:12].reshape(4, 3), plan.latch[12:16]
            if restarts:
                assert_allclose(swing_start[[1, 2]], [progress, progress])
                assert_allclose(
                    liftoff[[1, 2]], p_WF0[[1, 2]] - [STUB_BACKOFF, 0.0, 0.0], atol=1e-9
                )
                # From the next tick the reference starts over at the backed-off point.
                self.update(dut, context)
                restarted = dut.calc_plan(context)
                assert_allclose(restarted.p_ref[[1, 2]], liftoff[[1, 2]], atol=1e-9)
            else:
                assert_array_equal(swing_start[[1, 2]], [0.0, 0.0])
                assert_allclose(liftoff[[1, 2]], p_WF0[[1, 2]], atol=1e-12)
                assert_array_less(p_WF0[[1, 2], 0] + 0.05, plan.p_ref[[1, 2], 0])

    # ----- robustness ----------------------------------------------------------------------

    def test_non_finite_inputs_keep_the_latch(self):
        """A non-finite input (or a zero quaternion) gives no plan (ok False): the state
        (latch, previous contact, reference) is kept through the update, and the
        references are the last ones at rest (finite). Good inputs plan again."""
        inputs, _, _ = self.diagonal_swing_inputs(progress=0.3)
        dut, context = self.make_dut()
        self.fix(dut, context, inputs)
        Simulator(dut, context).Initialize()  # the initialization event: one tick
        self.update(dut, context)
        state = self.state(context)
        reference = dut.swing_reference_output.Eval(context).copy()
        zero_quaternion = inputs.base_state.copy()
        zero_quaternion[0:4] = 0.0
        for name, index, value in (
            ("base_state", 5, np.nan),
            ("base_state", 0, None),
            ("joint_positions", 4, np.nan),
            ("joint_velocities", 3, np.nan),
            ("swing_progress", 1, np.nan),
            ("swing_duration", 2, np.inf),
            ("footholds", 7, np.inf),
            ("swing_heights", 1, np.inf),
            ("swing_lift_fractions", 2, np.nan),
        ):
            good = getattr(inputs, name) if hasattr(inputs, name) else np.full(4, -1.0)
            if value is None:
                bad = zero_quaternion
            else:
                bad = good.copy()
                bad[index] = value
            dut.GetInputPort(name).FixValue(context, bad)
            self.assertFalse(dut.calc_plan(context).ok, name)
            for _ in range(2):
                self.update(dut, context)
                assert_array_equal(self.state(context), state, err_msg=name)
                p_ref, v_ref, a_ref = self.references(dut, context)
                assert_array_equal(p_ref.reshape(12), reference, err_msg=name)
                assert_array_equal(v_ref, 0.0)
                assert_array_equal(a_ref, 0.0)
                assert_array_equal(dut.swing_reference_output.Eval(context), reference)
            dut.GetInputPort(name).FixValue(context, good)
            self.assertTrue(dut.calc_plan(context).ok, name)


if __name__ == "__main__":
    unittest.main()
