"""The body's line along a flight (planning/flight_line.py), from the stair model's flight
output, and the body reference that climbs it over the MPC's horizon."""

import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.planning.flight_line import flight_line
from quad_drake.terrain import stair_inference as si
from quad_drake.terrain.stair_model import flight_vector


def _flight_output(stations=(1.0, 1.3, 1.6), heights=(0.15, 0.30, 0.45), found=2, tread=0.3):
    flight = si.Flight(
        stations=np.array(stations),
        half_widths=np.full(len(stations), 0.02),
        heights=np.array(heights),
        found=found,
        frontier=2.0,
        ground=0.0,
        rise=0.15,
        tread=tread,
    )
    return flight_vector(flight, np.array([1.0, 0.0]))


class TestFlightLine(unittest.TestCase):
    def test_ramps_one_tread_long_centred_on_each_riser(self):
        line = flight_line(_flight_output())
        assert_allclose(
            line.height(np.array([0.5, 0.85, 1.0, 1.15, 1.3, 1.45, 2.0])),
            [0.0, 0.0, 0.075, 0.15, 0.225, 0.30, 0.45],
            atol=1e-12,
        )

    def test_slope_is_rise_over_tread_on_the_flight(self):
        line = flight_line(_flight_output())
        assert_allclose(line.slope(np.array([0.6, 1.1, 1.4, 1.7, 2.0])), [0, 0.5, 0.5, 0.5, 0])

    def test_irregular_rises(self):
        line = flight_line(_flight_output(heights=(0.13, 0.30, 0.44)))
        assert_allclose(line.rises, [0.13, 0.17, 0.14])
        self.assertAlmostEqual(float(line.slope(1.3)), 0.17 / 0.3)

    def test_no_line_before_a_riser(self):
        self.assertIsNone(flight_line(_flight_output(stations=(), heights=(), found=0)))


class TestBodyReferenceClimbs(unittest.TestCase):
    def test_height_and_vertical_velocity_follow_the_line(self):
        from pydrake.systems.analysis import Simulator

        from quad_drake.planning.body_reference import BodyReference, BodyReferenceParams
        from quad_drake.robot.model import Robot, RobotConfig

        robot = Robot(RobotConfig("a1"))
        dut = BodyReference(
            robot=robot, params=BodyReferenceParams(), horizon_steps=10, mpc_dt=0.03, flight=True
        )
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        p_WB = np.array([1.1, 0.0, 0.45])
        feet = robot.nominal_p_BF + p_WB
        feet[:, 2] = 0.15
        dut.base_state_input.FixValue(context, np.concatenate([[1, 0, 0, 0], p_WB, np.zeros(6)]))
        dut.command_input.FixValue(context, [0.3, 0.0, 0.0])
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        dut.contact_input.FixValue(context, np.ones(4))
        dut.flight_input.FixValue(context, _flight_output())
        simulator.AdvanceTo(2.0)  # the filtered command reaches 0.3 m/s
        rows = dut.reference_trajectory_output.Eval(context).reshape(10, 12)
        # On the flight's 0.5 slope: z rises 0.5 x the distance, at vz = 0.5 vx.
        assert_allclose(rows[:, 11], 0.5 * rows[:, 9], atol=1e-9)
        assert_allclose(np.diff(rows[:, 5]), 0.5 * np.diff(rows[:, 3]), atol=1e-9)
        self.assertGreater(rows[0, 9], 0.25)


if __name__ == "__main__":
    unittest.main()
