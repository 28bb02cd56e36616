"""Tests the terrains: height_at against the collision geometry, known stair heights, and
validate()'s key-naming errors."""

import math
import unittest

import numpy as np
from numpy.testing import assert_allclose
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from quad_drake.scenario import Scenario
from quad_drake.terrain.terrains import (
    GROUND_HALF_EXTENT,
    Flat,
    Rough,
    Slope,
    Stairs,
    Step,
    TerrainError,
)

_PROBE = 0.002
"""Vertical offset of the probes above and below height_at [m]."""

_EDGE_CLEARANCE = 0.01
"""Probes stay this far from any discontinuity of height_at [m]."""


def _query_object(terrain):
    """The SceneGraph QueryObject of a plant holding only `terrain`."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(Scenario().plant_config, builder)
    terrain.add_to_plant(plant, 0.8)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    scene_graph_context = scene_graph.GetMyContextFromRoot(context)
    return scene_graph.get_query_output_port().Eval(scene_graph_context)


def _probe_points(terrain, max_grade):
    """Grid points (x, y, h) whose height_at neighbourhood of radius _EDGE_CLEARANCE varies
    no more than a surface of slope max_grade would (i.e. away from edges)."""
    x, y = np.meshgrid(np.arange(-2.013, 8.0, 0.061), np.arange(-1.507, 1.6, 0.097))
    x, y = x.ravel(), y.ravel()
    h = terrain.height_at(x, y)
    keep = np.ones(x.shape, dtype=bool)
    for angle in np.arange(8) * math.pi / 4:
        h_near = terrain.height_at(
            x + _EDGE_CLEARANCE * math.cos(angle), y + _EDGE_CLEARANCE * math.sin(angle)
        )
        keep &= np.abs(h_near - h) <= max_grade * _EDGE_CLEARANCE * 1.001 + 1e-12
    return x[keep], y[keep], h[keep]


class TestHeightMatchesGeometry(unittest.TestCase):
    """height_at(x, y) is the top of the collision geometry registered by add_to_plant."""

    CASES = {
        "flat": (Flat(), 0.0),
        "stairs_up": (Stairs(), 0.0),
        "stairs_down": (Stairs(descending=True), 0.0),
        "stairs_irregular": (
            Stairs(step_heights=[0.10, 0.18, 0.05, 0.12], num_steps=4, step_depth=0.35),
            0.0,
        ),
        "stairs_yaw20": (Stairs(yaw_deg=20.0), 0.0),
        "stairs_down_yaw-20": (Stairs(descending=True, yaw_deg=-20.0, start_x=1.2), 0.0),
        "step": (Step(height=0.10, x=0.10, depth=0.30, width=0.20, y=-0.20), 0.0),
        "slope": (Slope(angle_deg=15.0), math.tan(math.radians(15.0))),
        "rough": (Rough(amplitude=0.03, cell_size=0.2, length=1.0, width=0.6, seed=3), 0.0),
    }

    def test_height_is_geometry_top(self):
        """(x, y, h + 2 mm) is outside every geometry and (x, y, h - 2 mm) inside one."""
        for name, (dut, max_grade) in self.CASES.items():
            with self.subTest(terrain=name):
                dut.validate()
                query = _query_object(dut)
                x, y, h = _probe_points(dut, max_grade)
                self.assertGreater(len(x), 500)
                threshold = 2 * _PROBE
                for xi, yi, hi in zip(x, y, h):
                    above = query.ComputeSignedDistanceToPoint([xi, yi, hi + _PROBE], threshold)
                    below = query.ComputeSignedDistanceToPoint([xi, yi, hi - _PROBE], threshold)
                    self.assertTrue(
                        all(d.distance > 0 for d in above),
                        f"({xi:.3f}, {yi:.3f}, {hi:.3f} + probe) is inside geometry",
                    )
                    self.assertTrue(
                        any(d.distance < 0 for d in below),
                        f"({xi:.3f}, {yi:.3f}, {hi:.3f} - probe) is in no geometry",
                    )
                # The sample must see every level of the terrain, not only the ground.
                if hasattr(dut, "levels"):
                    for level in dut.levels():
                        self.assertTrue(np.any(np.abs(h - level) < 1e-12), level)
                elif isinstance(dut, Step):
                    self.assertTrue(np.any(h == dut.height))
                elif isinstance(dut, Slope):
                    self.assertTrue(np.any(np.abs(h - dut.rise) < 1e-12))
                    self.assertTrue(np.any((h > 0) & (h < dut.rise)))

    def test_ground_extent(self):
        """Every terrain stands on the 30 m ground slab whose top is z = 0."""
        for name, (dut, _) in self.CASES.items():
            with self.subTest(terrain=name):
                ground = dut.blocks()[0]
                assert_allclose(ground.size[:2], [2 * GROUND_HALF_EXTENT] * 2)
                assert_allclose(ground.center[2] + ground.size[2] / 2, 0.0, atol=1e-15)


class TestRough(unittest.TestCase):
    def test_cells_are_seeded_and_within_the_amplitude(self):
        dut = Rough(amplitude=0.03, cell_size=0.2, length=1.0, width=0.6, seed=3)
        heights = dut.heights()
        self.assertEqual(heights.shape, (5, 3))
        self.assertTrue(np.all((heights >= 0) & (heights <= 0.03)))
        assert_allclose(heights, Rough(**{**dut.__dict__}).heights())
        self.assertFalse(np.allclose(heights, Rough(seed=4, length=1.0, width=0.6).heights()))
        # The cell (1, 2) spans x in [0.7, 0.9], y in [0.1, 0.3]; outside the patch, level.
        assert_allclose(dut.height_at(0.8, 0.2), heights[1, 2])
        assert_allclose(dut.height_at(np.array([0.4, 1.6]), np.array([0.0, 0.0])), [0.0, 0.0])

    def test_bad_values(self):
        for dut, key in (
            (Rough(amplitude=0.0), "amplitude"),
            (Rough(cell_size=0.01), "cell_size"),
            (Rough(length=20.0), "length"),
        ):
            with self.subTest(key=key), self.assertRaises(TerrainError) as raised:
                dut.validate()
            self.assertIn(f"terrain.{key}", str(raised.exception))


class TestStairs(unittest.TestCase):
    """Known heights and riser bookkeeping of the default flight (0.15 x 0.30, 5 steps,
    first riser at x = 0.8, width 1.6, landing 1.5)."""

    def test_known_heights(self):
        """Heights before, on, atop, beyond and beside the flight."""
        dut = Stairs()
        x = np.array([0.5, 0.85, 1.25, 2.1, 3.0, 3.6, 1.0, 1.0])
        y = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.81, -0.81])
        assert_allclose(
            dut.height_at(x, y), [0.0, 0.15, 0.30, 0.75, 0.75, 0.0, 0.0, 0.0], atol=1e-12
        )
        assert_allclose(dut.height_at(0.85, 0.79), 0.15)
        assert_allclose(dut.levels(), [0.0, 0.15, 0.30, 0.45, 0.60, 0.75], atol=1e-12)
        assert_allclose(dut.edges_u(), [0.0, 0.3, 0.6, 0.9, 1.2], atol=1e-12)
        assert_allclose(dut.top_level, 0.75)

    def test_height_at_is_vectorised(self):
        """height_at broadcasts its arguments and agrees with the scalar calls."""
        dut = Stairs()
        x = np.linspace(0.0, 4.0, 7)[:, np.newaxis]
        y = np.array([[0.0, 0.5, 1.0]])
        heights = dut.height_at(x, y)
        self.assertEqual(heights.shape, (7, 3))
        for i in range(7):
            for j in range(3):
                assert_allclose(heights[i, j], dut.height_at(x[i, 0], y[0, j]))

    def test_descending(self):
        """Descending: the robot's origin is on the 0.75 m platform; the flight goes down."""
        dut = Stairs(descending=True)
        assert_allclose(dut.levels(), [0.75, 0.60, 0.45, 0.30, 0.15, 0.0], atol=1e-12)
        x = np.array([0.0, -0.65, 0.85, 1.25, 2.1, -0.75])
        assert_allclose(
            dut.height_at(x, np.zeros_like(x)), [0.75, 0.75, 0.60, 0.45, 0.0, 0.0], atol=1e-12
        )
        assert_allclose(dut.height_at(0.0, 0.81), 0.0)
        # The top platform is the landing behind the first riser.
        (_, platform, *_) = dut.blocks()
        assert_allclose(platform.center, [0.8 - 0.75, 0.0, 0.375])
        assert_allclose(platform.size, [1.5, 1.6, 0.75])

    def test_irregular_rises(self):
        """step_heights gives each rise; the levels are their running sums."""
        dut = Stairs(step_heights=[0.10, 0.20, 0.05], num_steps=3)
        assert_allclose(dut.levels(), [0.0, 0.10, 0.30, 0.35], atol=1e-12)
        assert_allclose(dut.top_level, 0.35)
        x = np.array([0.9, 1.2, 1.5, 2.5])
        assert_allclose(dut.height_at(x, 0 * x), [0.10, 0.30, 0.35, 0.35], atol=1e-12)
        assert_allclose(
            Stairs(step_heights=[0.10, 0.20, 0.05], num_steps=3, descending=True).levels(),
            [0.35, 0.25, 0.05, 0.0],
            atol=1e-12,
        )

    def test_irregular_treads(self):
        """step_depths gives each tread between successive risers."""
        dut = Stairs(step_heights=[0.10, 0.20, 0.05], step_depths=[0.26, 0.32], num_steps=3)
        dut.validate()
        assert_allclose(dut.edges_u(), [0.0, 0.26, 0.58], atol=1e-12)
        x = np.array([0.85, 1.07, 1.37, 1.39, 2.5])
        assert_allclose(dut.height_at(x, 0 * x), [0.10, 0.30, 0.30, 0.35, 0.35], atol=1e-12)

    def test_yaw(self):
        """The flight turns by yaw_deg about the vertical through (start_x, 0)."""
        dut = Stairs(yaw_deg=20.0)
        yaw = math.radians(20.0)
        u = np.array([-0.1, 0.15, 0.45, 1.3])
        v = np.array([0.0, 0.7, -0.7, 0.0])
        x = 0.8 + np.cos(yaw) * u - np.sin(yaw) * v
        y = np.sin(yaw) * u + np.cos(yaw) * v
        assert_allclose(dut.height_at(x, y), [0.0, 0.15, 0.30, 0.75], atol=1e-12)
        # 0.75 m sideways of the top landing's axis point is beside the turned flight...
        x_side = 0.8 + np.cos(yaw) * 2.0 + np.sin(yaw) * 0.85
        y_side = np.sin(yaw) * 2.0 - np.cos(yaw) * 0.85
        assert_allclose(dut.height_at(x_side, y_side), 0.0)
        # ... though it is within the unturned flight's width.
        self.assertLess(abs(y_side), 0.8)
        assert_allclose(Stairs().height_at(x_side, y_side), 0.75)

    def test_risers_passed(self):
        """risers_passed counts the risers behind the point along the flight."""
        dut = Stairs()
        for x, expected in [(0.5, 0), (0.85, 1), (1.25, 2), (1.75, 4), (2.1, 5), (5.0, 5)]:
            self.assertEqual(dut.risers_passed(x, 0.0), expected, x)
        yaw = math.radians(30.0)
        turned = Stairs(yaw_deg=30.0)
        self.assertEqual(turned.risers_passed(0.8 + 0.45 * math.cos(yaw), 0.45 * math.sin(yaw)), 2)

    def test_past_last_riser(self):
        """past_last_riser: beyond the last riser (x = 2.0) by the margin, within the width."""
        dut = Stairs()
        self.assertTrue(dut.past_last_riser(2.1, 0.0, 0.05))
        self.assertFalse(dut.past_last_riser(2.1, 0.0, 0.2))
        self.assertFalse(dut.past_last_riser(1.9, 0.0, 0.0))
        self.assertFalse(dut.past_last_riser(2.1, 0.9, 0.05))
        down = Stairs(descending=True)
        self.assertFalse(down.past_last_riser(0.0, 0.0, 0.05))
        self.assertTrue(down.past_last_riser(2.1, 0.0, 0.05))
        self.assertEqual(down.height_at(2.1, 0.0), 0.0)


class TestValidate(unittest.TestCase):
    """validate() accepts the defaults and names the offending key of a bad terrain."""

    def test_defaults_are_valid(self):
        """The default of every terrain validates."""
        for dut in [Flat(), Stairs(), Stairs(descending=True), Step(), Slope()]:
            dut.validate()

    def test_bad_values(self):
        """TerrainError whose message starts with 'terrain.<key>:'."""
        cases = [
            (Stairs(step_height=0.0), "step_height"),
            (Stairs(step_height=-0.1), "step_height"),
            (Stairs(step_height=0.6), "step_height"),
            (Stairs(num_steps=0), "num_steps"),
            (Stairs(step_heights=[0.1, 0.1], num_steps=3), "step_heights"),
            (Stairs(step_heights=[0.1, 0.0], num_steps=2), "step_heights"),
            (Stairs(step_depth=3.0), "step_depth"),  # 0.8 + 15 + 1.5: deeper than the world
            (Stairs(step_depth=0.0), "step_depth"),
            (Stairs(step_depths=[0.3, 0.3], num_steps=2), "step_depths"),
            (Stairs(step_depths=[0.3, 0.0], num_steps=3), "step_depths"),
            (Stairs(width=-1.0), "width"),
            (Stairs(yaw_deg=90.0), "yaw_deg"),
            (Stairs(landing_depth=0.0), "landing_depth"),
            (Step(height=-0.05), "height"),
            (Step(x=14.9), "x"),
            (Slope(angle_deg=50.0), "angle_deg"),
            (Slope(length=14.0), "length"),
        ]
        for dut, key in cases:
            with self.subTest(terrain=dut):
                with self.assertRaisesRegex(TerrainError, rf"^terrain\.{key}: "):
                    dut.validate()
