"""The blind stair model as a system: its map (treads steppable, the predicted noses not,
guessed beyond its frontier), what the planner does with a guess (the blind swing, an
open touchdown gate), and the LeafSystem on fixed inputs."""

import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.planning.footholds import path_guessed
from quad_drake.robot.model import Robot, RobotConfig
from quad_drake.terrain import stair_inference as si
from quad_drake.terrain.stair_model import StairModel, StairModelParams, flight_map
from quad_drake.terrain.terrain_map import GUESSED_VARIANCE, TerrainMapParams


def _flight():
    """Risers at x = 1.0 (found) and 1.3 (predicted), then a frontier at 1.45."""
    return si.Flight(
        stations=np.array([1.0, 1.3]),
        half_widths=np.array([0.015, 0.03]),
        heights=np.array([0.15, 0.30]),
        found=1,
        frontier=1.45,
        ground=0.0,
        rise=0.15,
        tread=0.3,
    )


class TestFlightMap(unittest.TestCase):
    def setUp(self):
        self.terrain = flight_map(_flight(), [1.0, 0.0], TerrainMapParams(), center_xy=[1.0, 0.0])

    def test_heights_of_the_levels(self):
        heights = self.terrain.height_at(np.array([[0.6, 0.0], [1.15, 0.2], [1.4, -0.3]]))
        assert_allclose(heights, [0.0, 0.15, 0.30], atol=1e-9)

    def test_noses_unsteppable_treads_steppable(self):
        steppable = self.terrain.steppable_layer()
        cells = self.terrain.cell_of(np.array([[0.6, 0.0], [1.0, 0.0], [1.15, 0.0], [1.3, 0.0]]))
        assert_allclose(steppable[cells[:, 0], cells[:, 1]], [True, False, True, False])

    def test_guessed_beyond_the_frontier(self):
        guessed = self.terrain.guessed_at(np.array([[1.4, 0.0], [1.5, 0.0], [1.9, 0.0]]))
        assert_allclose(guessed, [False, True, True])
        # The guess: the last level continues.
        self.assertAlmostEqual(float(self.terrain.height_at(np.array([1.8, 0.0]))), 0.30)
        self.assertGreaterEqual(GUESSED_VARIANCE, 1.0)

    def test_a_swing_into_the_guess_is_flagged(self):
        start = np.array([[1.1, 0.0, 0.17], [1.1, 0.0, 0.17]])
        end = np.array([[1.25, 0.0, 0.17], [1.6, 0.0, 0.32]])
        assert_allclose(path_guessed(self.terrain, start, end), [False, True])


class TestPlannerOnTheModelMap(unittest.TestCase):
    """The footstep planner fed the model's map: a swing that ends in the guess keeps the
    blind swing height (-1), and a foot above the guess is not refused a touchdown."""

    def _planner(self, p_WB, feet, contact):
        from pydrake.systems.analysis import Simulator

        from quad_drake.planning.footstep_planner import FootstepPlanner, FootstepPlannerParams

        robot = Robot(RobotConfig("a1"))
        dut = FootstepPlanner(
            robot=robot, params=FootstepPlannerParams(foothold_height="liftoff"), terrain_map=True
        )
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        dut.base_state_input.FixValue(context, np.concatenate([[1, 0, 0, 0], p_WB, np.zeros(6)]))
        dut.command_input.FixValue(context, [0.3, 0.0, 0.0])
        dut.swing_progress_input.FixValue(context, np.full(4, 0.3))
        dut.swing_duration_input.FixValue(context, np.full(4, 0.25))
        dut.stance_duration_input.FixValue(context, np.full(4, 0.25))
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        dut.contact_input.FixValue(context, contact)
        terrain = flight_map(_flight(), [1.0, 0.0], TerrainMapParams(), center_xy=p_WB[:2])
        dut.terrain_map_input.FixValue(context, terrain)
        simulator.Initialize()
        return dut, context

    def test_swing_into_the_guess_keeps_the_blind_apex(self):
        robot = Robot(RobotConfig("a1"))
        p_WB = np.array([1.25, 0.0, 0.6])
        feet = robot.nominal_p_BF + p_WB
        feet[:, 2] = [0.32, 0.32, 0.17, 0.17]
        dut, context = self._planner(p_WB, feet, [0.0, 1.0, 1.0, 0.0])
        heights = dut.swing_heights_output.Eval(context)
        # FR lifts off at 1.44 toward the guess beyond 1.45: blind; RL swings on the tread.
        self.assertEqual(heights[0], -1.0)
        self.assertGreater(heights[3], 0.0)

    def test_touchdown_gate_open_over_the_guess(self):
        robot = Robot(RobotConfig("a1"))
        p_WB = np.array([1.35, 0.0, 0.6])
        feet = robot.nominal_p_BF + p_WB
        feet[:, 2] = [0.50, 0.50, 0.50, 0.50]  # every sole 18 cm above the mapped 0.30
        dut, context = self._planner(p_WB, feet, np.zeros(4))
        gate = dut.touchdown_gate_output.Eval(context)
        # The front feet (x 1.53) are over the guess; the hind (x 1.16) over the tread.
        assert_allclose(gate, [1.0, 1.0, 0.0, 0.0])


class TestStairModelSystem(unittest.TestCase):
    def test_a_higher_touchdown_becomes_a_riser_on_the_map(self):
        from pydrake.systems.analysis import Simulator

        robot = Robot(RobotConfig("a1"))
        dut = StairModel(
            robot=robot, params=StairModelParams(enabled=True), map_params=TerrainMapParams()
        )
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        r = robot.foot_radius
        feet = np.array([[0.19, -0.13, r], [0.19, 0.13, r], [-0.19, -0.13, r], [-0.19, 0.13, r]])
        dut.base_state_input.FixValue(
            context, np.concatenate([[1, 0, 0, 0], [0, 0, 0.3], np.zeros(6)])
        )
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        dut.contact_input.FixValue(context, np.ones(4))
        dut.detected_contact_input.FixValue(context, np.ones(4))
        simulator.AdvanceTo(0.1)
        self.assertEqual(dut.flight_output.Eval(context)[2], 0.0)
        # FR lands 15 cm up at x = 0.40.
        feet[0] = [0.40, -0.13, 0.15 + r]
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        simulator.AdvanceTo(0.2)
        flight = dut.flight_output.Eval(context)
        self.assertEqual(flight[2], 1.0)  # one riser found
        self.assertAlmostEqual(flight[4], 0.15, delta=1e-6)  # its rise
        self.assertTrue(0.19 < flight[7] < 0.40)  # between the feet on either side
        terrain = dut.terrain_map_output.Eval(context)
        assert_allclose(
            terrain.height_at(np.array([[0.0, 0.0], [0.45, 0.0]])), [0.0, 0.15], atol=1e-9
        )


if __name__ == "__main__":
    unittest.main()
