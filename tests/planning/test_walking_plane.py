"""Walking plane (eq. 6), body height above it (3.2), pitch/roll references (eq. 7-8) and
velocity heuristics (3.3), with the sign conventions checked against Drake's RollPitchYaw."""

import math
import unittest

import numpy as np
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from quad_drake.planning.pitch_roll_heuristics import (
    PAPER_K_OX,
    PAPER_K_OY,
    PAPER_K_VX,
    PAPER_K_VY,
    PitchRollHeuristics,
    velocity_heuristics,
)
from quad_drake.planning.walking_plane import (
    body_height_above_plane,
    contact_points_in_body,
    desired_height_W,
    fit_walking_plane,
    height_reference_shift,
    normal_in_yaw_frame,
    paper_normal,
    paper_plane_normal,
    pitch_roll_from_normal,
    plane_from_paper_normal,
    plane_height_at,
    plane_in_world,
    record_touchdown,
    update_contact_points,
    walking_plane_reference,
)

DEG = math.pi / 180
# Nominal A1-like footprint, rows FR, FL, RR, RL (x forward, y left).
FOOTPRINT = np.array([[0.18, -0.13], [0.18, 0.13], [-0.18, -0.13], [-0.18, 0.13]])


def rotation(roll=0.0, pitch=0.0, yaw=0.0) -> np.ndarray:
    return RotationMatrix(RollPitchYaw(roll, pitch, yaw)).matrix()


def points_on_plane(R_plane, p0, xy=FOOTPRINT) -> np.ndarray:
    """Points p0 + R_plane [x, y, 0]: on the plane through p0 with normal R_plane e_z."""
    local = np.column_stack([xy, np.zeros(len(xy))])
    return p0 + local @ R_plane.T


def angle_between(a, b) -> float:
    cosine = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.acos(min(1.0, max(-1.0, cosine)))


class TestFitWalkingPlane(unittest.TestCase):
    def setUp(self):
        # Plane tilted 10 deg in pitch and 5 deg in roll, 0.28 m below the body origin.
        self.R_plane = rotation(roll=5 * DEG, pitch=10 * DEG)
        self.p0 = np.array([0.02, -0.01, -0.28])
        self.normal = self.R_plane[:, 2]
        self.offset = self.normal @ self.p0
        self.points = points_on_plane(self.R_plane, self.p0)

    def test_recovers_tilted_plane_from_four_points_exactly(self):
        fit = fit_walking_plane(self.points)
        self.assertTrue(fit.valid)
        assert_allclose(fit.normal, self.normal, atol=1e-12)
        self.assertAlmostEqual(fit.offset, self.offset, places=12)
        assert_allclose(self.points @ fit.normal, fit.offset, atol=1e-12)
        self.assertAlmostEqual(
            body_height_above_plane(fit.normal, fit.offset), -self.offset, places=12
        )
        self.assertGreater(body_height_above_plane(fit.normal, fit.offset), 0.25)

    def test_three_points_are_enough(self):
        fit = fit_walking_plane(self.points[:3])
        self.assertTrue(fit.valid)
        assert_allclose(fit.normal, self.normal, atol=1e-12)

    def test_agrees_with_eq6_for_coplanar_points(self):
        """Eq. 6 verbatim gives n = normal / offset, which points down (body to plane)."""
        n = paper_plane_normal(self.points)
        fit = fit_walking_plane(self.points)
        assert_allclose(n, paper_normal(fit.normal, fit.offset), rtol=1e-10)
        self.assertLess(n[2], 0.0)
        normal, offset = plane_from_paper_normal(n)
        assert_allclose(normal, self.normal, atol=1e-12)
        self.assertAlmostEqual(offset, self.offset, places=12)

    def test_recovers_plane_from_noisy_points_approximately(self):
        rng = np.random.default_rng(7)
        noisy = self.points + rng.normal(scale=0.002, size=self.points.shape)
        fit = fit_walking_plane(noisy)
        self.assertTrue(fit.valid)
        self.assertLess(angle_between(fit.normal, self.normal), 2.0 * DEG)
        self.assertAlmostEqual(fit.offset, self.offset, delta=0.005)
        # Many noisy points: much closer.
        xy = rng.uniform([-0.2, -0.15], [0.2, 0.15], size=(400, 2))
        many = points_on_plane(self.R_plane, self.p0, xy) + rng.normal(scale=0.002, size=(400, 3))
        fit = fit_walking_plane(many)
        self.assertLess(angle_between(fit.normal, self.normal), 0.2 * DEG)
        self.assertAlmostEqual(fit.offset, self.offset, delta=0.001)

    def test_normal_points_up(self):
        for points in (self.points, self.points[::-1], -self.points * [1, 1, -1]):
            self.assertGreater(fit_walking_plane(points).normal[2], 0.0)
        self.assertLess(fit_walking_plane(self.points, up=(0, 0, -1)).normal[2], 0.0)

    def test_plane_through_the_origin(self):
        """n . X = 1 cannot represent it (eq. 6 singular); the TLS fit is fine."""
        points = points_on_plane(self.R_plane, np.zeros(3))
        self.assertEqual(np.linalg.matrix_rank(points), 2)
        fit = fit_walking_plane(points)
        self.assertTrue(fit.valid)
        assert_allclose(fit.normal, self.normal, atol=1e-12)
        self.assertAlmostEqual(fit.offset, 0.0, places=12)
        with self.assertRaises(ValueError):
            paper_normal(fit.normal, fit.offset)

    def test_fit_in_body_frame_equals_fit_in_world(self):
        """The paper fits in the body frame; TLS is rigid-motion invariant."""
        R_WB = rotation(roll=0.1, pitch=-0.2, yaw=0.7)
        p_WB = np.array([1.0, -2.0, 0.4])
        points_W = self.points @ R_WB.T + p_WB
        points_B = contact_points_in_body(points_W, R_WB, p_WB)
        assert_allclose(points_B, self.points, atol=1e-12)
        fit_B = fit_walking_plane(points_B, up=R_WB.T @ [0, 0, 1])
        normal_W, offset_W = plane_in_world(fit_B.normal, fit_B.offset, R_WB, p_WB)
        fit_W = fit_walking_plane(points_W)
        assert_allclose(normal_W, fit_W.normal, atol=1e-12)
        self.assertAlmostEqual(offset_W, fit_W.offset, places=12)

    def test_collinear_points_flagged(self):
        line = np.array(
            [[0.18, 0.0, -0.28], [0.06, 0.0, -0.28], [-0.06, 0.0, -0.28], [-0.18, 0.0, -0.28]]
        )
        for points in (
            line,
            line + [0.0, 0.0005, 0.0] * np.array([[1], [-1], [1], [-1]]),
            line[:2],
            np.repeat(line[:1], 4, axis=0),
        ):
            fit = fit_walking_plane(points)
            self.assertFalse(fit.valid, points)
            # Fallback: the level plane through the points' mean.
            assert_allclose(fit.normal, [0.0, 0.0, 1.0])
            self.assertAlmostEqual(fit.offset, -0.28, places=12)

    def test_wall_like_fit_flagged(self):
        """Feet spread more in height than sideways: a plane steeper than max_tilt."""
        points = np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0], [0.2, 0.01, 0.3], [-0.2, 0.01, 0.3]])
        self.assertFalse(fit_walking_plane(points).valid)
        self.assertTrue(fit_walking_plane(points, max_tilt=89.9 * DEG).valid)

    def test_non_finite_rows_ignored_and_bad_shape_rejected(self):
        points = self.points.copy()
        points[2] = np.nan
        fit = fit_walking_plane(points)
        self.assertTrue(fit.valid)
        assert_allclose(fit.normal, self.normal, atol=1e-12)
        self.assertFalse(fit_walking_plane(np.full((4, 3), np.nan)).valid)
        with self.assertRaises(ValueError):
            fit_walking_plane(np.zeros(12))


class TestPitchRollFromNormal(unittest.TestCase):
    """Eq. 7-8 in Drake's RollPitchYaw: pitch > 0 is nose DOWN, roll > 0 is left side UP."""

    def check_parallel(self, pitch, roll, normal):
        """The body attitude Ry(pitch) Rx(roll) has its z axis along the normal."""
        assert_allclose(rotation(roll=roll, pitch=pitch)[:, 2], normal, atol=1e-12)

    def test_flat(self):
        for normal in ([0, 0, 1], [0, 0, -1], [0, 0, 3.5]):
            assert_allclose(pitch_roll_from_normal(normal), [0.0, 0.0], atol=1e-15)
            assert_allclose(pitch_roll_from_normal(normal, exact=True), [0.0, 0.0], atol=1e-15)

    def test_slope_rising_along_heading_gives_nose_up(self):
        alpha = 15 * DEG
        up = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])  # z = tan(alpha) x
        for normal in (up, -up / 0.3):  # ours, and the paper's downward n (eq. 6)
            for exact in (False, True):
                pitch, roll = pitch_roll_from_normal(normal, exact=exact)
                self.assertAlmostEqual(pitch, -alpha, places=12)
                self.assertAlmostEqual(roll, 0.0, places=12)
        # Nose up in Drake's convention: the body x axis climbs by alpha.
        body_x = rotation(pitch=pitch)[:, 0]
        assert_allclose(body_x, [math.cos(alpha), 0.0, math.sin(alpha)], atol=1e-12)
        self.check_parallel(pitch, roll, up)

    def test_slope_rising_to_the_left_gives_left_side_up_roll(self):
        beta = 15 * DEG
        up = np.array([0.0, -math.sin(beta), math.cos(beta)])  # z = tan(beta) y
        pitch, roll = pitch_roll_from_normal(up)
        self.assertAlmostEqual(roll, beta, places=12)
        self.assertAlmostEqual(pitch, 0.0, places=12)
        body_y = rotation(roll=roll)[:, 1]
        assert_allclose(body_y, [0.0, math.cos(beta), math.sin(beta)], atol=1e-12)
        self.check_parallel(pitch, roll, up)
        # The paper's (downward) orientation gives the same angles.
        assert_allclose(pitch_roll_from_normal(-up), [pitch, roll], atol=1e-12)

    def test_combined_tilt_exact_and_eq7(self):
        roll, pitch = 5 * DEG, 10 * DEG
        normal = rotation(roll=roll, pitch=pitch)[:, 2]
        assert_allclose(pitch_roll_from_normal(normal, exact=True), [pitch, roll], atol=1e-12)
        eq7_pitch, eq8_roll = pitch_roll_from_normal(normal)
        self.assertAlmostEqual(eq8_roll, roll, places=12)
        self.assertAlmostEqual(eq7_pitch, math.asin(normal[0]), places=12)
        self.assertAlmostEqual(eq7_pitch, pitch, delta=0.001)
        self.assertGreater(abs(eq7_pitch - pitch), 1e-4)

    def test_eq7_eq8_verbatim_with_the_papers_normal(self):
        """arccos(n_x/|n|) - pi/2 and -arccos(n_y/|n|) + pi/2 with n from eq. 6 (level
        body, feet below it)."""
        R_plane = rotation(roll=-7 * DEG, pitch=-12 * DEG)
        points = points_on_plane(R_plane, np.array([0.0, 0.0, -0.3]))
        n = paper_plane_normal(points)
        norm = np.linalg.norm(n)
        pitch, roll = pitch_roll_from_normal(fit_walking_plane(points).normal)
        self.assertAlmostEqual(pitch, math.acos(n[0] / norm) - math.pi / 2, places=12)
        self.assertAlmostEqual(roll, -math.acos(n[1] / norm) + math.pi / 2, places=12)
        self.assertAlmostEqual(roll, -7 * DEG, places=12)

    def test_normal_in_yaw_frame(self):
        """Facing +y (yaw 90 deg) up a slope rising along world +y: nose up, no roll."""
        alpha = 15 * DEG
        normal_W = np.array([0.0, -math.sin(alpha), math.cos(alpha)])
        normal_Y = normal_in_yaw_frame(normal_W, math.pi / 2)
        pitch, roll = pitch_roll_from_normal(normal_Y)
        self.assertAlmostEqual(pitch, -alpha, places=12)
        self.assertAlmostEqual(roll, 0.0, places=12)
        # The reference attitude Rz(yaw) Ry(pitch) Rx(roll) is parallel to the plane.
        assert_allclose(rotation(roll, pitch, math.pi / 2)[:, 2], normal_W, atol=1e-12)


class TestHeightReference(unittest.TestCase):
    def test_flat_ground(self):
        normal, offset = np.array([0.0, 0.0, 1.0]), 0.05
        self.assertAlmostEqual(desired_height_W(normal, offset, [3.0, -1.0], 0.3), 0.35)
        self.assertAlmostEqual(height_reference_shift(normal, offset, [3.0, -1.0, 0.30], 0.3), 0.05)
        self.assertAlmostEqual(plane_height_at(normal, offset, [3.0, -1.0]), 0.05)

    def test_slope_along_normal_and_vertical(self):
        alpha = 20 * DEG
        normal = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])
        offset = 0.0  # through the world origin: z = tan(alpha) x
        x = 0.5
        z = desired_height_W(normal, offset, [x, 0.0], 0.3)
        self.assertAlmostEqual(z, math.tan(alpha) * x + 0.3 / math.cos(alpha), places=12)
        self.assertAlmostEqual(body_height_above_plane(normal, offset, [x, 0.0, z]), 0.3, places=12)
        self.assertAlmostEqual(
            desired_height_W(normal, offset, [x, 0.0], 0.3, along_normal=False),
            math.tan(alpha) * x + 0.3,
            places=12,
        )

    def test_staircase_front_higher(self):
        """Rear feet on a tread, front feet on the next one 15 cm up; level body 0.28 m
        above the lower tread: the reference is nose up and higher."""
        h_star, rise = 0.28, 0.15
        z_feet = np.array([rise, rise, 0.0, 0.0])  # FR, FL, RR, RL
        points_W = np.column_stack([FOOTPRINT, z_feet])
        p_WB = np.array([0.0, 0.0, h_star])
        reference = walking_plane_reference(points_W, p_WB, 0.0, h_star)
        self.assertTrue(reference.valid)
        alpha = math.atan2(rise, 0.36)
        self.assertLess(reference.pitch, 0.0)  # nose up in Drake's convention
        self.assertAlmostEqual(reference.pitch, -alpha, places=12)
        self.assertAlmostEqual(reference.roll, 0.0, places=12)
        self.assertGreater(rotation(pitch=reference.pitch)[2, 0], 0.0)  # body x climbs
        shift = height_reference_shift(reference.normal_W, reference.offset_W, p_WB, h_star)
        self.assertGreater(shift, 0.0)
        self.assertAlmostEqual(shift, rise / 2 + h_star / math.cos(alpha) - h_star, places=12)
        self.assertAlmostEqual(reference.height, p_WB[2] + shift, places=12)

    def test_staircase_through_the_history_and_the_body_frame(self):
        """Standing on the lower tread, then the front feet touch down on the upper one;
        the body-frame fit (paper) moved to world equals the world reference."""
        h_star, rise = 0.28, 0.15
        standing = np.column_stack([FOOTPRINT, np.zeros(4)])
        points_W = update_contact_points(np.zeros((4, 3)), standing, [1, 1, 1, 1])
        stepped = standing + [[0.05, 0, rise], [0.05, 0, rise], [0, 0, 0], [0, 0, 0]]
        points_W = update_contact_points(
            points_W, stepped, [1, 1, 1, 1], previous_contact=[0, 0, 1, 1]
        )
        assert_allclose(points_W[:, 2], [rise, rise, 0.0, 0.0])
        R_WB, p_WB = rotation(pitch=-5 * DEG), np.array([0.02, 0.0, h_star])
        fit_B = fit_walking_plane(
            contact_points_in_body(points_W, R_WB, p_WB), up=R_WB.T @ [0, 0, 1]
        )
        normal_W, offset_W = plane_in_world(fit_B.normal, fit_B.offset, R_WB, p_WB)
        reference = walking_plane_reference(points_W, p_WB[:2], 0.0, h_star)
        assert_allclose(normal_W, reference.normal_W, atol=1e-12)
        self.assertAlmostEqual(offset_W, reference.offset_W, places=12)
        self.assertLess(reference.pitch, 0.0)
        self.assertGreater(height_reference_shift(normal_W, offset_W, p_WB, h_star), 0.0)

    def test_degenerate_history_falls_back_to_level_at_mean_foot_height(self):
        points_W = np.array([[0.2, 0.0, 0.1], [0.1, 0.0, 0.1], [0.0, 0.0, 0.1], [-0.1, 0.0, 0.1]])
        reference = walking_plane_reference(points_W, [0.0, 0.0], 0.3, 0.28)
        self.assertFalse(reference.valid)
        assert_allclose([reference.pitch, reference.roll], [0.0, 0.0], atol=1e-15)
        self.assertAlmostEqual(reference.height, 0.38, places=12)


class TestVelocityHeuristics(unittest.TestCase):
    def test_defaults_are_the_papers_a1_values(self):
        heuristics = PitchRollHeuristics()
        self.assertEqual(
            (heuristics.k_vx, heuristics.k_ox, heuristics.k_vy, heuristics.k_oy),
            (0.072, 0.047, -0.33, 0.00027),
        )
        self.assertEqual(
            (PAPER_K_VX, PAPER_K_OX, PAPER_K_VY, PAPER_K_OY), (0.072, 0.047, -0.33, 0.00027)
        )
        heuristics.validate()

    def test_arithmetic(self):
        command = np.array([0.5, -0.2, 0.3])  # [vx, vy, wz] in the yaw frame
        pitch, roll = velocity_heuristics(command)
        self.assertAlmostEqual(pitch, 0.072 * 0.5 + 0.047, places=15)
        self.assertAlmostEqual(roll, -0.33 * -0.2 + 0.00027, places=15)
        custom = PitchRollHeuristics(k_vx=0.1, k_ox=-0.01, k_vy=0.2, k_oy=0.02)
        assert_allclose(custom.offsets([1.0, 2.0]), [0.1 - 0.01, 0.4 + 0.02], atol=1e-15)
        assert_allclose(velocity_heuristics([0.0, 0.0]), [0.047, 0.00027], atol=1e-15)

    def test_added_to_the_plane_reference(self):
        points_W = np.column_stack([FOOTPRINT, np.zeros(4)])
        reference = walking_plane_reference(
            points_W,
            [0.0, 0.0],
            0.0,
            0.28,
            v_desired_Y=[0.4, 0.1],
            heuristics=PitchRollHeuristics(),
        )
        self.assertAlmostEqual(reference.pitch, 0.072 * 0.4 + 0.047, places=15)
        self.assertAlmostEqual(reference.roll, -0.33 * 0.1 + 0.00027, places=15)
        with self.assertRaises(ValueError):
            walking_plane_reference(
                points_W, [0.0, 0.0], 0.0, 0.28, heuristics=PitchRollHeuristics()
            )

    def test_validate_names_the_key(self):
        for key, value in (
            ("k_vx", float("nan")),
            ("k_ox", 2.7),
            ("k_vy", "fast"),
            ("k_oy", float("inf")),
        ):
            heuristics = PitchRollHeuristics(**{key: value})
            with self.assertRaisesRegex(ValueError, rf"^controller\.heuristics\.{key}: "):
                heuristics.validate()


class TestContactHistory(unittest.TestCase):
    def setUp(self):
        self.points = np.arange(12.0).reshape(4, 3)

    def test_record_touchdown_sets_one_slot_per_leg(self):
        before = self.points.copy()
        after = record_touchdown(self.points, 2, [9.0, 8.0, 7.0])
        assert_allclose(self.points, before)  # not modified in place
        assert_allclose(after[2], [9.0, 8.0, 7.0])
        assert_allclose(np.delete(after, 2, axis=0), np.delete(before, 2, axis=0))
        for leg in (-1, 4, 1.5, True):
            with self.assertRaises(ValueError):
                record_touchdown(self.points, leg, [0.0, 0.0, 0.0])
        with self.assertRaises(ValueError):
            record_touchdown(self.points[:3], 0, [0.0, 0.0, 0.0])

    def test_trot_keeps_the_last_contact_of_each_leg(self):
        """Alternating diagonal pairs (FR+RL, FL+RR) stepping 0.1 m forward each time."""
        points = np.column_stack([FOOTPRINT, np.zeros(4)])
        feet = points.copy()
        for pair in ([0, 3], [1, 2], [0, 3], [1, 2], [0, 3]):
            for leg in pair:
                feet[leg, 0] += 0.1
                points = record_touchdown(points, leg, feet[leg])
        assert_allclose(points[:, 0], FOOTPRINT[:, 0] + [0.3, 0.2, 0.2, 0.3])
        assert_allclose(points, feet)

    def test_update_in_stance_and_touchdown_modes(self):
        feet = self.points + 100.0
        stance = update_contact_points(self.points, feet.reshape(-1), [1, 0, 0, 1])
        assert_allclose(stance[[0, 3]], feet[[0, 3]])
        assert_allclose(stance[[1, 2]], self.points[[1, 2]])
        touchdown = update_contact_points(
            self.points,
            feet,
            [True, True, False, True],
            previous_contact=[True, False, False, True],
        )
        assert_allclose(touchdown[1], feet[1])
        assert_allclose(np.delete(touchdown, 1, axis=0), np.delete(self.points, 1, axis=0))

    def test_in_body_frame_matches_drake_and_moving_the_traces(self):
        X_WB1 = RigidTransform(RollPitchYaw(0.1, -0.2, 0.7), [1.0, 2.0, 0.3])
        X_WB2 = RigidTransform(RollPitchYaw(-0.05, 0.1, 0.9), [1.3, 2.1, 0.35])
        points_W = np.column_stack([FOOTPRINT, [0.0, 0.05, 0.1, 0.0]])
        points_B1 = contact_points_in_body(points_W, X_WB1.rotation().matrix(), X_WB1.translation())
        assert_allclose(points_B1, X_WB1.inverse().multiply(points_W.T).T, atol=1e-12)
        # The paper moves the traces by the body's displacement X_B2B1; same result.
        moved = (X_WB2.inverse() @ X_WB1).multiply(points_B1.T).T
        points_B2 = contact_points_in_body(points_W, X_WB2.rotation().matrix(), X_WB2.translation())
        assert_allclose(points_B2, moved, atol=1e-12)


if __name__ == "__main__":
    unittest.main()
