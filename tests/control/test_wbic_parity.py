"""The WBIC's compiled task hierarchy against the numpy one it replaced, on a recorded stairs
climb (every tick's inputs to the whole-body controller)."""

import unittest

import numpy as np

from quad_drake.control.whole_body_controller import WholeBodyController
from quad_drake.robot.model import Robot
from quad_drake.scenario import load_scenario
from tests.recorded import recorded_inputs
from tests.reference import hierarchy as reference


class WbicParityTest(unittest.TestCase):
    def test_recorded_climb_matches_numpy_hierarchy(self):
        scenario = load_scenario(scenario_name="stairs_blind_15cm")
        controller = scenario.controller.resolved()
        robot = Robot(scenario.robot)
        dut = WholeBodyController(
            robot=robot, params=controller.whole_body, force_limits=controller.force_limits
        )
        oracle = WholeBodyController(
            robot=robot, params=controller.whole_body, force_limits=controller.force_limits
        )
        # The same controller with the hierarchy it had before it was compiled.
        oracle._hierarchy = reference.prioritized_commands
        context = dut.CreateDefaultContext()
        oracle_context = oracle.CreateDefaultContext()
        recorded = recorded_inputs("whole_body_controller")
        ticks = len(recorded["base_state"])
        swing_ticks = 0
        for tick in range(ticks):
            for system, system_context in ((dut, context), (oracle, oracle_context)):
                for index in range(system.num_input_ports()):
                    port = system.get_input_port(index)
                    if port.get_name() in recorded:
                        port.FixValue(system_context, recorded[port.get_name()][tick])
            solution = dut.calc_solution(context)
            expected = oracle.calc_solution(oracle_context)
            self.assertTrue(solution.ok, solution.status)
            swing_ticks += int(not solution.stance.all())
            for name in ("qddot_cmd", "delta_q", "qdot_cmd", "tau", "q_desired"):
                np.testing.assert_allclose(
                    getattr(solution, name), getattr(expected, name), rtol=0, atol=1e-9
                )
        # The recording has swing legs (the foot tasks), not only stances.
        self.assertGreater(swing_ticks, ticks // 2)
