"""The elevation map (F5, Fankhauser et al. 2018): fusion, outliers, the foothold search, and
the map of a known staircase seen by the simulated head camera."""

import unittest

import numpy as np
import numpy.testing as npt
import pytest

from quad_drake.terrain.terrain_map import (
    ElevationMap,
    MapFilter,
    TerrainMapParams,
    nearest_steppable,
)


class TestFusion(unittest.TestCase):
    def test_repeated_measurements_shrink_the_variance(self):
        rng = np.random.default_rng(0)
        terrain = ElevationMap(TerrainMapParams(size=0.2, resolution=0.02))
        variances = []
        for _ in range(30):
            points = np.array([[0.0, 0.0, 0.10 + 0.01 * rng.standard_normal()]])
            terrain.fuse(points, 1e-4)
            variances.append(
                terrain.variance[terrain.cell_of([0.0, 0.0])[0], terrain.cell_of([0.0, 0.0])[1]]
            )
        self.assertTrue(np.all(np.diff(variances) < 0))
        npt.assert_allclose(variances[-1], 1e-4 / 30, rtol=1e-6)
        self.assertAlmostEqual(float(terrain.height_at([0.0, 0.0])), 0.10, delta=0.01)

    def test_an_outlier_is_rejected(self):
        terrain = ElevationMap(TerrainMapParams(size=0.2, resolution=0.02))
        for _ in range(10):
            terrain.fuse([[0.0, 0.0, 0.05]], 1e-4)
        before = float(terrain.height_at([0.0, 0.0]))
        counts = terrain.fuse([[0.0, 0.0, 0.60]], 1e-4)
        self.assertEqual(counts["outliers"], 1)
        self.assertEqual(float(terrain.height_at([0.0, 0.0])), before)

    def test_a_lasting_change_is_fused_at_its_second_reading(self):
        """A rejected reading widens the cell's variance to the disagreement: the next reading
        like it is fused (the map is not locked to what it saw first), and a wild reading
        followed by ordinary ones leaves the height where it was."""
        terrain = ElevationMap(TerrainMapParams(size=0.2, resolution=0.02))
        for _ in range(10):
            terrain.fuse([[0.0, 0.0, 0.05]], 1e-6)
        self.assertEqual(terrain.fuse([[0.0, 0.0, 0.20]], 1e-6)["outliers"], 1)
        npt.assert_allclose(terrain.height_at([0.0, 0.0]), 0.05)
        self.assertEqual(terrain.fuse([[0.0, 0.0, 0.20]], 1e-6)["outliers"], 0)
        npt.assert_allclose(terrain.height_at([0.0, 0.0]), 0.20, atol=1e-4)

        terrain.fuse([[0.0, 0.0, 0.90]], 1e-6)  # one wild reading
        terrain.fuse([[0.0, 0.0, 0.20]], 1e-6)
        npt.assert_allclose(terrain.height_at([0.0, 0.0]), 0.20, atol=1e-4)
        cell = tuple(terrain.cell_of([0.0, 0.0]))
        self.assertLess(terrain.variance[cell], 2e-6)

    def test_motion_update_and_recentering(self):
        terrain = ElevationMap(
            TerrainMapParams(size=0.4, resolution=0.02),
            map_filter=MapFilter(motion_variance_rate=1e-3),
        )
        terrain.fuse([[0.1, 0.0, 0.2]], 1e-4)
        cell = tuple(terrain.cell_of([0.1, 0.0]))
        terrain.grow_variance(2.0)
        npt.assert_allclose(terrain.variance[cell], 1e-4 + 2e-3)
        terrain.recenter([0.1, 0.0])  # the window moves 5 cells; the point keeps its place
        self.assertAlmostEqual(float(terrain.height_at([0.1, 0.0])), 0.2)
        terrain.recenter([5.0, 0.0])  # far away: everything forgotten
        self.assertFalse(terrain.known().any())


def _step_map():
    """A 10 cm step at x = 0 (x < 0 at 0, x >= 0 at 0.10), every cell known."""
    terrain = ElevationMap(
        TerrainMapParams(size=0.6, resolution=0.02), map_filter=MapFilter(edge_margin=0.04)
    )
    centers = terrain.cell_centers()
    z = np.where(centers[..., 0] >= -1e-9, 0.10, 0.0)
    terrain.fuse(np.concatenate([centers.reshape(-1, 2), z.reshape(-1, 1)], axis=1), 1e-6)
    return terrain


class TestSteppableAndSearch(unittest.TestCase):
    def step_map(self):
        return _step_map()

    def test_edges_are_unsteppable_and_treads_steppable(self):
        terrain = self.step_map()
        steppable = terrain.steppable()
        x = terrain.cell_centers()[..., 0]
        resolution, constants = terrain.params.resolution, terrain.filter
        k = int(round(constants.normal_radius / resolution))
        inner = (slice(k, -k), slice(k, -k))  # the window's border has no neighbours
        self.assertFalse(steppable[inner][np.abs(x[inner]) < constants.edge_margin].any())
        # The plane fit widens the edge by normal_radius, the margin by edge_margin.
        clear = constants.normal_radius + constants.edge_margin + resolution + 1e-9
        self.assertTrue(steppable[inner][np.abs(x[inner]) > clear].all())

    def test_search_returns_the_nearest_steppable_cell_within_the_radius(self):
        terrain = self.step_map()
        steppable = terrain.steppable()
        centers = terrain.cell_centers()
        # A Raibert point on the nose: the nearest safe cell is on the tread's side, at the
        # margin (or the floor's, equally near); both are within 7 cm.
        candidates = centers[steppable]
        index = nearest_steppable(candidates, [0.005, 0.0], radius=0.10)
        self.assertIsNotNone(index)
        found = candidates[index]
        i, j = terrain.cell_of(found)
        self.assertTrue(steppable[i, j])
        best = np.min(np.hypot(*(centers[steppable] - [0.005, 0.0]).T))
        self.assertAlmostEqual(float(np.hypot(*(found - [0.005, 0.0]))), best, places=12)
        # A radius smaller than the margin finds nothing.
        self.assertIsNone(nearest_steppable(candidates, [0.005, 0.0], radius=0.02))
        # A point already steppable is its own answer.
        npt.assert_allclose(
            candidates[nearest_steppable(candidates, [0.2, 0.0], 0.1)], [0.2, 0.0], atol=1e-12
        )


class TestMapperTiming(unittest.TestCase):
    def test_frame_fused_with_the_pose_of_its_sample_instant(self):
        """The camera samples at t = 0 and the frame is fused at 0.05 s; the base moved up
        5 cm in between: the map must use the pose at t = 0 (flat ground at 0), not the
        pose at fusion time (which would put the ground at +5 cm)."""
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
        from pydrake.systems.sensors import ImageDepth32F

        from quad_drake.sensors.depth_camera import DepthCameraParams
        from quad_drake.terrain.terrain_mapper import TerrainMapper

        camera = DepthCameraParams(dropout=0.0)
        X_BC = camera.X_BC()
        p_WB = np.array([0.0, 0.0, 0.30])
        rays_W = camera.rays_C() @ X_BC.rotation().matrix().T
        p_WC = p_WB + X_BC.translation()
        with np.errstate(divide="ignore"):
            depth = np.where(rays_W[..., 2] < 0, -p_WC[2] / rays_W[..., 2], np.inf)
        image = ImageDepth32F(camera.width, camera.height)
        image.mutable_data[:, :, 0] = depth.astype(np.float32)

        class Pose(LeafSystem):
            def __init__(self):
                super().__init__()
                self.DeclareVectorOutputPort("base_state", 13, self._calc)

            def _calc(self, context, output: BasicVector):
                z = p_WB[2] + (0.05 if context.get_time() > 0.02 else 0.0)
                output.SetFromVector(np.concatenate([[1.0, 0, 0, 0], p_WB[:2], [z], np.zeros(6)]))

        builder = DiagramBuilder()
        pose = builder.AddSystem(Pose())
        mapper = builder.AddSystem(TerrainMapper(camera=camera, params=TerrainMapParams()))
        builder.Connect(pose.get_output_port(), mapper.base_state_input)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        mapper_context = mapper.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        mapper.depth_input.FixValue(mapper_context, image)
        simulator.AdvanceTo(0.06)
        terrain = mapper.terrain_map_output.Eval(mapper_context)
        known = terrain.known()
        self.assertGreater(known.sum(), 200)
        npt.assert_allclose(terrain.height[known], 0.0, atol=0.01)


class TestCameraMapOfStairs(unittest.TestCase):
    def test_map_of_a_known_staircase(self):
        """The head camera (VTK, noise and dropout) looking at 15 cm stairs from the A1's
        standing pose 0.45 m before the first riser: over the cells it saw, the map's height
        is within 1 cm rms of the terrain; the riser edges are unsteppable, the treads'
        middles steppable."""
        from pydrake.common import RandomGenerator
        from pydrake.math import RigidTransform
        from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
        from pydrake.multibody.tree import SpatialInertia
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import ConstantVectorSource

        from quad_drake.sensors.depth_camera import DepthCameraParams, add_depth_camera
        from quad_drake.terrain.terrain_mapper import TerrainMapper
        from quad_drake.terrain.terrains import Stairs

        stairs = Stairs(step_height=0.15, step_depth=0.30, num_steps=5, start_x=0.8)
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.001), builder)
        stairs.add_to_plant(plant, 0.8)
        trunk = plant.AddRigidBody("trunk", SpatialInertia.SolidSphereWithMass(1.0, 0.05))
        p_WB = np.array([0.35, 0.0, 0.30])
        plant.WeldFrames(plant.world_frame(), trunk.body_frame(), RigidTransform(p_WB))
        plant.Finalize()
        camera = DepthCameraParams()
        noise = add_depth_camera(
            builder, plant=plant, scene_graph=scene_graph, body=trunk, params=camera
        )
        mapper = builder.AddSystem(TerrainMapper(camera=camera, params=TerrainMapParams()))
        base = builder.AddSystem(
            ConstantVectorSource(np.concatenate([[1.0, 0, 0, 0], p_WB, np.zeros(6)]))
        )
        builder.Connect(noise.depth_output, mapper.depth_input)
        builder.Connect(base.get_output_port(), mapper.base_state_input)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        diagram.SetRandomContext(simulator.get_mutable_context(), RandomGenerator(3))
        simulator.AdvanceTo(1.0)  # 10 frames
        terrain = mapper.terrain_map_output.Eval(
            mapper.GetMyContextFromRoot(simulator.get_context())
        )
        known = terrain.known()
        centers = terrain.cell_centers()
        truth = stairs.height_at(centers[..., 0], centers[..., 1])
        # Cells at least 1.5 cells from a riser: a cell at a riser holds points of its face
        # too (the rendered depth there is off by up to ~1 cm), so it has no single height;
        # those are the cells the traversability layer marks unsteppable anyway.
        u = centers[..., 0] - stairs.start_x
        edges = stairs.edges_u()
        away = np.min(np.abs(u[..., None] - edges), axis=-1) > 1.5 * terrain.params.resolution
        observed = known & away
        self.assertGreater(observed.sum(), 500)
        # Tread 1 (the 60 deg mount sees about 1 m ahead of the trunk standing).
        self.assertGreater(centers[..., 0][observed].max(), stairs.start_x + 0.18)
        error = terrain.height[observed] - truth[observed]
        self.assertLess(float(np.sqrt(np.mean(error**2))), 0.01)
        steppable = terrain.steppable()
        near_edge = known & (np.min(np.abs(u[..., None] - edges), axis=-1) < 0.01)
        self.assertGreater(near_edge.sum(), 10)
        self.assertFalse(steppable[near_edge].any())
        # The tread's middle: farther than normal_radius + edge_margin from its edges.
        mid_tread = known & (np.abs(u - 0.15) < 0.04) & (np.abs(centers[..., 1]) < 0.3)
        self.assertGreater(mid_tread.sum(), 10)
        self.assertGreater(steppable[mid_tread].mean(), 0.9)


class TestFootholdAdaptation(unittest.TestCase):
    def test_raibert_point_on_a_nose_moves_to_the_tread(self):
        from quad_drake.planning.footholds import adapt_footholds, path_clearance

        terrain = _step_map()
        footholds = np.array(
            [[0.01, 0.0, 0.02], [0.2, 0.1, 0.02], [-0.2, 0.0, 0.02], [0.0, 0.1, 0.02]]
        )
        swing = np.array([True, True, False, True])
        adapted = adapt_footholds(terrain, footholds, swing, radius=0.1, foot_radius=0.02)
        steppable = terrain.steppable()
        for leg in (0, 1, 3):
            i, j = terrain.cell_of(adapted[leg, :2])
            self.assertTrue(steppable[i, j], leg)
            self.assertAlmostEqual(adapted[leg, 2], terrain.height[i, j] + 0.02)
        self.assertGreater(abs(adapted[0, 0]), 0.04)  # off the edge
        npt.assert_allclose(adapted[2], footholds[2])  # stance: untouched
        # The swing from the floor up onto the step clears the step by the clearance.
        apex = path_clearance(
            terrain, [[-0.1, 0.0, 0.02]], [[0.1, 0.0, 0.12]], 0.05, foot_radius=0.02
        )
        npt.assert_allclose(apex, [0.05], atol=1e-9)

    def test_latched_tread_and_edge_fallback(self):
        """A swing latched to the floor stays on the floor although the Raibert point moved
        to the step; with no steppable cell in reach the foothold takes the highest height
        under the foot (the step, at its nose), not the edge cell's blend."""
        from quad_drake.planning.footholds import adapt_footholds

        terrain = _step_map()
        footholds = np.array([[0.06, 0.0, 0.0]] * 4)
        swing = np.array([True, False, False, False])
        latched = np.array([0.02, np.nan, np.nan, np.nan])  # the floor's foot-centre height
        adapted = adapt_footholds(
            terrain, footholds, swing, radius=0.2, foot_radius=0.02, latched_heights=latched
        )
        self.assertLess(adapted[0, 0], 0.0)
        self.assertAlmostEqual(adapted[0, 2], 0.02)
        # Nothing on its tread within the radius: the foothold keeps the latched height.
        short = adapt_footholds(
            terrain, footholds, swing, radius=0.1, foot_radius=0.02, latched_heights=latched
        )
        self.assertAlmostEqual(short[0, 2], 0.02)
        free = adapt_footholds(terrain, footholds, swing, radius=0.2, foot_radius=0.02)
        self.assertGreater(free[0, 0], 0.0)  # the nearest steppable cell, on the step
        self.assertAlmostEqual(free[0, 2], 0.12)
        # Nothing steppable within 1 cm of the nose: the height is the step's.
        edge = adapt_footholds(
            terrain, np.array([[0.005, 0.0, 0.0]] * 4), swing, radius=0.01, foot_radius=0.02
        )
        self.assertAlmostEqual(edge[0, 2], 0.12)

    def test_swing_lifts_first_only_for_a_riser_just_ahead(self):
        from quad_drake.planning.footholds import riser_distance

        terrain = _step_map()  # riser at x = 0, 10 cm
        start = [[-0.05, 0.0, 0.02], [-0.25, 0.0, 0.02], [0.05, 0.0, 0.12]]
        end = [[0.15, 0.0, 0.12], [0.05, 0.0, 0.12], [0.25, 0.0, 0.12]]
        npt.assert_array_equal(
            riser_distance(terrain, start, end, foot_radius=0.02) <= 0.10, [True, False, False]
        )  # 5 cm before it; 25 cm before it; on the step already


class TestNormals(unittest.TestCase):
    def test_noisy_flat_tread_stays_steppable(self):
        """5 mm height noise on a level map (the camera's at 1.3 m): the averaged normals
        keep it steppable (from neighbouring cells alone, n_z < 0.98 on many cells)."""
        terrain = ElevationMap(TerrainMapParams(size=0.6, resolution=0.02))
        centers = terrain.cell_centers().reshape(-1, 2)
        z = np.random.default_rng(5).normal(0.0, 0.005, len(centers))
        terrain.fuse(np.column_stack([centers, z]), 1e-6)
        inner = (slice(4, -4), slice(4, -4))
        self.assertGreater(terrain.steppable()[inner].mean(), 0.99)
        raw = ElevationMap(
            TerrainMapParams(size=0.6, resolution=0.02), map_filter=MapFilter(normal_radius=0.0)
        )
        raw.fuse(np.column_stack([centers, z]), 1e-6)
        self.assertLess(raw.steppable()[inner].mean(), 0.9)


class TestPerceptiveScenario(unittest.TestCase):
    @pytest.mark.slow
    def test_stairs_perceptive_maps_the_stairs_while_walking(self):
        from pydrake.geometry import Meshcat

        from quad_drake.scenario import load_scenario
        from quad_drake.simulation.runner import RunOptions, run_scenario

        scenario = load_scenario(scenario_name="stairs_perceptive_15cm")
        meshcat = Meshcat()
        report = run_scenario(
            scenario, "stairs_perceptive_15cm", RunOptions(duration=2.5, meshcat=meshcat)
        )
        self.assertFalse(report["fell"], report["fall_reason"])
        # 10 Hz camera: ~25 frames fused.
        self.assertGreaterEqual(report["timing"]["terrain_mapper"]["count"], 20)
        # The map built while trotting up to the stairs, through the Kalman estimate: within
        # 1 cm rms of the true terrain where it is flat (each frame fused with the pose of
        # its own instant; rolling feet in the estimator).
        self.assertGreater(report["terrain_map"]["known_cells"], 1000)
        self.assertLess(report["terrain_map"]["height_rms_error_m"], 0.01)
        # The overlay: the map's cells and the footholds are in the scene (and so in the
        # HTML replay, which keeps the last objects).
        self.assertTrue(meshcat.HasPath("/terrain_map/cells"))
        self.assertTrue(meshcat.HasPath("/terrain_map/foothold_0"))
        self.assertTrue(meshcat.HasPath("/terrain_map/planned_0"))  # before adaptation
        self.assertTrue(meshcat.HasPath("/terrain_map/walking_plane"))


def _fix_planner_inputs(dut, context, p_WB, *, progress, duration):
    """A FootstepPlanner's inputs for a base at rest at p_WB, FR in swing at `progress`,
    every swing and stance `duration` long (the feet and the map are the caller's)."""
    dut.base_state_input.FixValue(context, np.concatenate([[1, 0, 0, 0], p_WB, np.zeros(6)]))
    dut.command_input.FixValue(context, np.zeros(3))
    dut.contact_input.FixValue(context, [0.0, 1.0, 1.0, 1.0])
    dut.swing_progress_input.FixValue(context, np.full(4, progress))
    dut.swing_duration_input.FixValue(context, np.full(4, duration))
    dut.stance_duration_input.FixValue(context, np.full(4, duration))


class TestOverlayInputs(unittest.TestCase):
    def test_planner_reports_planned_and_adapted_footholds(self):
        """dut = FootstepPlanner with a map: a swing foot whose Raibert point is on a step's
        nose is planned there (planned_footholds) and adapted off it (footholds)."""
        from quad_drake.planning.footstep_planner import FootstepPlanner, FootstepPlannerParams
        from quad_drake.robot.model import Robot, RobotConfig

        robot = Robot(RobotConfig("a1"))
        dut = FootstepPlanner(robot=robot, params=FootstepPlannerParams(), terrain_map=True)
        context = dut.CreateDefaultContext()
        terrain = _step_map()
        # Base at rest with the front-right shoulder over the step's nose (x = 0).
        p_WB = np.array([-robot.p_BH[0, 0], 0.0, 0.3])
        feet = (robot.nominal_p_BF + p_WB).reshape(12)
        _fix_planner_inputs(dut, context, p_WB, progress=0.2, duration=0.15)
        dut.foot_positions_input.FixValue(context, feet)
        dut.terrain_map_input.FixValue(context, terrain)
        planned = dut.planned_footholds_output.Eval(context).reshape(4, 3)
        adapted = dut.footholds_output.Eval(context).reshape(4, 3)
        self.assertLess(abs(planned[0, 0]), 0.03)  # on the nose
        i, j = terrain.cell_of(adapted[0, :2])
        self.assertTrue(terrain.steppable()[i, j])
        npt.assert_allclose(planned[1:], adapted[1:])  # stance legs: their feet, both
        npt.assert_allclose(adapted[1:], feet.reshape(4, 3)[1:])

    def test_touchdown_gate_refuses_a_foot_above_the_mapped_ground(self):
        """touchdown_gate: 0 for a swing foot caught on the 10 cm step's nose (its centre
        still over the floor, its sole 10 cm above it), 1 once it is over the tread, and 1
        for the stance legs and without a map."""
        from quad_drake.planning.footstep_planner import FootstepPlanner, FootstepPlannerParams
        from quad_drake.robot.model import Robot, RobotConfig

        robot = Robot(RobotConfig("a1"))
        dut = FootstepPlanner(robot=robot, params=FootstepPlannerParams(), terrain_map=True)
        context = dut.CreateDefaultContext()
        p_WB = np.array([-0.2, 0.0, 0.3])
        feet = robot.nominal_p_BF + p_WB
        feet[:, 2] = robot.foot_radius
        _fix_planner_inputs(dut, context, p_WB, progress=0.8, duration=0.25)
        npt.assert_array_equal(dut.touchdown_gate_output.Eval(context), np.ones(4))  # no map
        dut.terrain_map_input.FixValue(context, _step_map())
        on_nose = feet.copy()
        on_nose[0] = [-0.012, 0.0, 0.10 + robot.foot_radius]
        dut.foot_positions_input.FixValue(context, on_nose.reshape(12))
        npt.assert_array_equal(dut.touchdown_gate_output.Eval(context), [0.0, 1.0, 1.0, 1.0])
        on_tread = on_nose.copy()
        on_tread[0, 0] = 0.03
        dut.foot_positions_input.FixValue(context, on_tread.reshape(12))
        npt.assert_array_equal(dut.touchdown_gate_output.Eval(context), np.ones(4))

    def test_lift_fraction_from_the_liftoff_point_all_swing(self):
        """A foot lifting off 4 cm before a riser rises first (swing_lift_fractions); the
        fraction is the lift-off point's for the whole swing, also once the foot is above
        the nose (from the foot's current position it would see no riser and drop to -1,
        the controller's default, jumping the horizontal reference forward mid-swing)."""
        from pydrake.systems.analysis import Simulator

        from quad_drake.planning.footstep_planner import (
            STEP_LIFT_FRACTION,
            FootstepPlanner,
            FootstepPlannerParams,
        )
        from quad_drake.robot.model import Robot, RobotConfig

        robot = Robot(RobotConfig("a1"))
        params = FootstepPlannerParams(foothold_height="liftoff", step_lift_fraction_at_riser=0.35)
        dut = FootstepPlanner(robot=robot, params=params, terrain_map=True)
        simulator = Simulator(dut)
        context = simulator.get_mutable_context()
        p_WB = np.array([-0.04 - robot.nominal_p_BF[0, 0], 0.0, 0.3])
        feet = robot.nominal_p_BF + p_WB
        feet[:, 2] = 0.02  # foot centres on the floor
        dut.base_state_input.FixValue(context, np.concatenate([[1, 0, 0, 0], p_WB, np.zeros(6)]))
        dut.command_input.FixValue(context, [0.3, 0.0, 0.0])
        dut.contact_input.FixValue(context, np.ones(4))
        dut.swing_progress_input.FixValue(context, np.zeros(4))
        dut.swing_duration_input.FixValue(context, np.full(4, 0.25))
        dut.stance_duration_input.FixValue(context, np.full(4, 0.25))
        dut.foot_positions_input.FixValue(context, feet.reshape(12))
        dut.terrain_map_input.FixValue(context, _step_map())
        simulator.AdvanceTo(0.01)
        dut.contact_input.FixValue(context, [0.0, 1.0, 1.0, 1.0])  # FR lifts off
        dut.swing_progress_input.FixValue(context, [0.05, 0.0, 0.0, 0.0])
        simulator.AdvanceTo(0.02)
        at_liftoff = dut.swing_lift_fractions_output.Eval(context).copy()
        self.assertGreater(at_liftoff[0], STEP_LIFT_FRACTION)
        npt.assert_allclose(at_liftoff[1:], -1.0)
        risen = feet.copy()
        risen[0] += [0.01, 0.0, 0.12]  # above the 10 cm nose, still behind it
        dut.foot_positions_input.FixValue(context, risen.reshape(12))
        simulator.AdvanceTo(0.03)
        npt.assert_allclose(dut.footholds_output.Eval(context)[:3], [0.1, -0.14, 0.12])
        npt.assert_allclose(dut.swing_lift_fractions_output.Eval(context), at_liftoff)

    def test_plane_plate_lies_on_the_plane(self):
        from quad_drake.visualization.terrain_map_visualizer import plane_pose

        normal = np.array([-0.3, 0.1, 1.0]) / np.linalg.norm([-0.3, 0.1, 1.0])
        points = np.array([[0.5, 0.1, 0.0], [0.9, -0.1, 0.3]])
        X = plane_pose(normal, 0.2, points)
        npt.assert_allclose(X.rotation().matrix()[:, 2], normal, atol=1e-12)
        self.assertAlmostEqual(float(normal @ X.translation()), 0.2)
        npt.assert_allclose(X.translation()[:2], points[:, :2].mean(axis=0))
