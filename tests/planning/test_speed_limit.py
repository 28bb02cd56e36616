"""The terrain speed limit (planning/speed_limit.py): slower only where the map shows steps."""

import math
import unittest

import numpy as np
import numpy.testing as npt
from pydrake.common.value import AbstractValue

from quad_drake.control.controller_config import ControllerConfig
from quad_drake.planning.speed_limit import SpeedLimitParams, TerrainSpeedLimit, strip_rise
from quad_drake.terrain.terrain_map import ElevationMap, TerrainMapParams

PARAMS = SpeedLimitParams(max_speed=0.25)


def _map(step_x=None, rise=0.18, known_x=None):
    """A 3 m map around the origin, known everywhere (or for x < known_x): flat at 0, and
    `rise` higher for x >= step_x."""
    terrain = ElevationMap(TerrainMapParams(size=3.0, resolution=0.02))
    x = terrain.cell_centers()[..., 0]
    if step_x is not None:
        terrain.height[:] = np.where(x >= step_x, rise, 0.0)
    terrain.variance[:] = 1e-4
    if known_x is not None:
        terrain.variance[x >= known_x] = np.inf
    return terrain


def _base_state(x=0.0, y=0.0, yaw=0.0):
    state = np.zeros(13)
    state[0:4] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    state[4:7] = [x, y, 0.3]
    return state


class TestSpeedLimit(unittest.TestCase):
    def _command(self, terrain, command, base_state=None, params=PARAMS):
        dut = TerrainSpeedLimit(params=params)
        context = dut.CreateDefaultContext()
        dut.command_input.FixValue(context, command)
        dut.base_state_input.FixValue(context, _base_state() if base_state is None else base_state)
        dut.terrain_map_input.FixValue(context, AbstractValue.Make(terrain))
        return dut.command_output.Eval(context)

    def test_ports(self):
        dut = TerrainSpeedLimit(params=PARAMS)
        self.assertEqual(dut.get_name(), "speed_limit")
        self.assertEqual(dut.command_output.size(), 3)

    def test_flat_ground_passes_the_command(self):
        npt.assert_array_equal(self._command(_map(), [0.4, 0.1, 0.5]), [0.4, 0.1, 0.5])

    def test_steps_ahead_cap_the_speed_keeping_its_direction(self):
        limited = self._command(_map(step_x=0.8), [0.4, 0.3, 0.5])
        npt.assert_allclose(math.hypot(limited[0], limited[1]), 0.25, rtol=1e-12)
        npt.assert_allclose(limited[0] / limited[1], 0.4 / 0.3, rtol=1e-12)
        self.assertEqual(limited[2], 0.5)  # the yaw rate is not limited
        # A command already within the limit is left as it is.
        npt.assert_array_equal(self._command(_map(step_x=0.8), [0.2, 0.0, 0.0]), [0.2, 0.0, 0.0])

    def test_only_steps_in_the_strip_count(self):
        # Beyond `ahead`, or more than `behind` behind the base: not limited.
        npt.assert_array_equal(self._command(_map(step_x=1.1), [0.4, 0.0, 0.0]), [0.4, 0.0, 0.0])
        npt.assert_array_equal(
            self._command(_map(step_x=-0.35, rise=-0.18), [0.4, 0.0, 0.0]), [0.4, 0.0, 0.0]
        )
        # Within `behind` (the hind legs still on the flight): limited.
        limited = self._command(_map(step_x=-0.25, rise=-0.18), [0.4, 0.0, 0.0])
        npt.assert_allclose(limited, [0.25, 0.0, 0.0], rtol=1e-12)
        # Heading along +y, the step in +x is beside the strip.
        npt.assert_array_equal(
            self._command(_map(step_x=0.3), [0.4, 0.0, 0.0], _base_state(yaw=math.pi / 2)),
            [0.4, 0.0, 0.0],
        )
        # A rise under min_rise (uneven ground, map noise) is no step.
        npt.assert_array_equal(
            self._command(_map(step_x=0.5, rise=0.04), [0.4, 0.0, 0.0]), [0.4, 0.0, 0.0]
        )

    def test_unknown_cells_do_not_count(self):
        unseen_step = _map(step_x=0.8, known_x=0.8)
        self.assertEqual(strip_rise(unseen_step, [0.0, 0.0], 0.0), 0.0)
        npt.assert_allclose(strip_rise(_map(step_x=0.8), [0.0, 0.0], 0.0), 0.18)
        empty = ElevationMap(TerrainMapParams(size=3.0, resolution=0.02))
        npt.assert_array_equal(self._command(empty, [0.4, 0.0, 0.0]), [0.4, 0.0, 0.0])

    def test_configuration(self):
        with self.assertRaisesRegex(
            ValueError, "speed_limit.max_speed: needs controller.perception"
        ):
            ControllerConfig(speed_limit=SpeedLimitParams(max_speed=0.25)).validate()
        for value in (-0.1, float("nan")):
            with self.assertRaisesRegex(ValueError, "controller.speed_limit.max_speed"):
                SpeedLimitParams(max_speed=value).validate()
        # The baseline (MIT's controller) has no limit.
        config = ControllerConfig(
            perception=True, baseline=True, speed_limit=SpeedLimitParams(max_speed=0.25)
        )
        self.assertFalse(config.resolved().speed_limit.enabled)


if __name__ == "__main__":
    unittest.main()
