"""The compiled swing controller (the feet from the leg kinematics, the plan) against the
numpy one it replaced (the feet from Pinocchio), on a recorded stairs climb."""

import unittest

import numpy as np

from quad_drake.control.swing_controller import REACHING, SwingController, SwingParams, plan_swing
from quad_drake.robot.model import Robot
from quad_drake.scenario import load_scenario
from tests.recorded import recorded_inputs
from tests.reference import swing_controller as reference


class SwingParityTest(unittest.TestCase):
    def test_recorded_climb_matches_numpy_plan(self):
        scenario = load_scenario(scenario_name="stairs_blind_15cm")
        robot = Robot(scenario.robot)
        params = scenario.controller.resolved().swing
        self.assertGreater(params.stub_distance, 0.0)  # the stumble restart is exercised
        dut = SwingController(robot=robot, params=params)
        oracle = reference.SwingController(robot=robot, params=params)
        context = dut.CreateDefaultContext()
        oracle_context = oracle.CreateDefaultContext()
        recorded = recorded_inputs("swing_controller")
        states = [recorded[f"state{i}"] for i in range(3)]
        ticks = len(recorded["base_state"])
        swings = restarts = 0
        for tick in range(ticks):
            for system, system_context in ((dut, context), (oracle, oracle_context)):
                for index in range(system.num_input_ports()):
                    port = system.get_input_port(index)
                    if port.get_name() in recorded:
                        port.FixValue(system_context, recorded[port.get_name()][tick])
                for i, value in enumerate(states):
                    system_context.SetDiscreteState(i, value)
            plan = dut.calc_plan(context)
            expected = oracle.calc_plan(oracle_context)
            self.assertTrue(plan.ok)
            for name in ("p_WF", "v_WF", "p_ref", "v_ref", "a_ref", "latch"):
                np.testing.assert_allclose(
                    getattr(plan, name), getattr(expected, name), rtol=0, atol=1e-9, err_msg=name
                )
            swings += int(np.sum(recorded["contact"][tick] < 0.5))
            start = expected.latch[12:16]
            restarts += int(np.sum((start > 0) & (start < REACHING)))
            # The next tick's state, as the reference's update writes it.
            states = [
                expected.latch,
                (recorded["contact"][tick] > 0.5).astype(float),
                expected.p_ref.reshape(12),
            ]
        self.assertGreater(swings, ticks)  # about two legs in swing, most ticks
        print(f"swing leg-ticks {swings}, stumble-restarted leg-ticks {restarts}")


class PlanSwingParityTest(unittest.TestCase):
    def test_random_plans_with_stumbles_and_reaches(self):
        """Random feet, latches and progress, so that the stumble restart and the reach
        down fire (the recorded climb has neither)."""
        rng = np.random.default_rng(7)
        params = reference.SwingParams(height=0.1, stub_distance=0.05, lift_fraction=0.1)
        stubbed = reached = 0
        for _ in range(2000):
            p_WF = rng.uniform([-0.3, -0.2, 0.0], [0.3, 0.2, 0.2], (4, 3))
            latch = np.concatenate(
                [
                    (p_WF + rng.normal(0, 0.05, (4, 3))).reshape(12),
                    rng.choice([0.0, 0.3, REACHING], 4),
                    rng.uniform(0.0, 0.1, 4),
                ]
            )
            inputs = dict(
                p_WF=p_WF,
                v_WF=rng.normal(0, 0.3, (4, 3)),
                stance=rng.random(4) < 0.4,
                was_stance=rng.random(4) < 0.3,
                latch_previous=latch,
                progress=rng.choice([rng.uniform(0, 1), 1.0, 0.2], 4),
                duration=np.full(4, 0.2),
                footholds=(p_WF + rng.normal([0.15, 0, 0.05], 0.05, (4, 3))).reshape(12),
                swing_heights=rng.uniform(0.05, 0.2, 4),
                lift_fractions=rng.uniform(0.0, 0.4, 4),
            )
            expected = reference.plan_swing(params=params, **inputs)
            plan = plan_swing(params=SwingParams(**vars(params)), **inputs)
            for name in ("p_ref", "v_ref", "a_ref", "latch"):
                np.testing.assert_allclose(
                    getattr(plan, name), getattr(expected, name), rtol=0, atol=1e-12, err_msg=name
                )
            start = expected.latch[12:16]
            stubbed += int(np.sum((start > 0) & (start < REACHING) & ~inputs["stance"]))
            reached += int(np.sum(start >= REACHING))
        self.assertGreater(stubbed, 50)
        self.assertGreater(reached, 50)
