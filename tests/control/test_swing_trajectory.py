"""The three-point Bezier swing (section 3.7): endpoints, apex, derivatives."""

import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.control.swing_trajectory import swing_reference

P0 = np.array([[0.1, -0.13, 0.02], [0.2, 0.13, 0.17], [-0.15, -0.13, 0.02], [0.0, 0.1, -0.1]])
PF = np.array([[0.3, -0.10, 0.02], [0.25, 0.13, 0.02], [-0.05, -0.15, 0.17], [0.0, 0.1, -0.1]])
HEIGHT = 0.08
DURATION = np.array([0.15, 0.15, 0.2, 0.1])


class TestSwingReference(unittest.TestCase):
    def test_endpoints_at_rest(self):
        for s, target in ((0.0, P0), (1.0, PF)):
            p, v, _ = swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION)
            assert_allclose(p, target, atol=1e-12)
            assert_allclose(v, np.zeros((4, 3)), atol=1e-12)

    def test_apex_height(self):
        """At mid-swing the foot is h_swing above the higher end point, at vertical rest."""
        p, v, _ = swing_reference(P0, PF, HEIGHT, np.full(4, 0.5), DURATION)
        assert_allclose(p[:, 2], np.maximum(P0[:, 2], PF[:, 2]) + HEIGHT, atol=1e-12)
        assert_allclose(v[:, 2], 0.0, atol=1e-12)
        samples = np.linspace(0, 1, 201)
        heights = np.array(
            [swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION)[0][:, 2] for s in samples]
        )
        assert_allclose(heights.max(axis=0), np.maximum(P0[:, 2], PF[:, 2]) + HEIGHT, atol=1e-9)

    def test_velocity_and_acceleration_match_finite_differences(self):
        """d/dt with s = t / T: central differences of p and v agree with v and a."""
        step = 1e-6
        for s in np.linspace(0.05, 0.95, 19):
            if abs(s - 0.5) < 0.01:
                continue  # the vertical acceleration switches branches at the apex
            t = s * DURATION
            p_plus, v_plus, _ = swing_reference(P0, PF, HEIGHT, (t + step) / DURATION, DURATION)
            p_minus, v_minus, _ = swing_reference(P0, PF, HEIGHT, (t - step) / DURATION, DURATION)
            _, v, a = swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION)
            assert_allclose((p_plus - p_minus) / (2 * step), v, rtol=1e-6, atol=1e-6)
            assert_allclose((v_plus - v_minus) / (2 * step), a, rtol=1e-4, atol=1e-3)

    def test_progress_is_clamped(self):
        p_before, _, _ = swing_reference(P0, PF, HEIGHT, np.full(4, -0.2), DURATION)
        p_after, _, _ = swing_reference(P0, PF, HEIGHT, np.full(4, 1.3), DURATION)
        assert_allclose(p_before, P0, atol=1e-12)
        assert_allclose(p_after, PF, atol=1e-12)


class TestLiftFirst(unittest.TestCase):
    def test_vertical_at_both_ends(self):
        """With lift_fraction a, the foot moves only vertically for s < a and s > 1 - a, and
        the derivatives still match finite differences."""
        a = 0.2
        for s in (0.05, 0.15, 0.85, 0.95):
            p, v, _ = swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION, lift_fraction=a)
            end = P0 if s < 0.5 else PF
            assert_allclose(p[:, :2], end[:, :2], atol=1e-12)
            assert_allclose(v[:, :2], 0.0, atol=1e-12)
        step = 1e-6
        for s in (0.3, 0.45, 0.6, 0.7):
            t = s * DURATION
            p_plus, _, _ = swing_reference(
                P0, PF, HEIGHT, (t + step) / DURATION, DURATION, lift_fraction=a
            )
            p_minus, _, _ = swing_reference(
                P0, PF, HEIGHT, (t - step) / DURATION, DURATION, lift_fraction=a
            )
            _, v, _ = swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION, lift_fraction=a)
            assert_allclose((p_plus - p_minus) / (2 * step), v, rtol=1e-6, atol=1e-6)


class TestApexPlateau(unittest.TestCase):
    """rise_fraction r < 0.5: the foot is at the apex from s = r to 1 - r (the stairs swing),
    and the derivatives still agree with finite differences."""

    def test_plateau_and_derivatives(self):
        r, a = 0.3, 0.15
        apex = np.maximum(P0[:, 2], PF[:, 2]) + HEIGHT
        for s in (0.3, 0.4, 0.5, 0.6, 0.7):
            p, v, _ = swing_reference(
                P0, PF, HEIGHT, np.full(4, s), DURATION, lift_fraction=a, rise_fraction=r
            )
            assert_allclose(p[:, 2], apex, atol=1e-12)
            assert_allclose(v[:, 2], 0.0, atol=1e-12)
        # Before the apex it is still rising; the horizontal motion has barely begun.
        p, _, _ = swing_reference(
            P0, PF, HEIGHT, np.full(4, 0.2), DURATION, lift_fraction=a, rise_fraction=r
        )
        self.assertTrue(np.all(p[:, 2] < apex - 1e-3))
        step = 1e-6
        for s in (0.1, 0.2, 0.45, 0.8, 0.9):
            t = s * DURATION
            kwargs = dict(lift_fraction=a, rise_fraction=r)
            p_plus, v_plus, _ = swing_reference(
                P0, PF, HEIGHT, (t + step) / DURATION, DURATION, **kwargs
            )
            p_minus, v_minus, _ = swing_reference(
                P0, PF, HEIGHT, (t - step) / DURATION, DURATION, **kwargs
            )
            _, v, acc = swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION, **kwargs)
            assert_allclose((p_plus - p_minus) / (2 * step), v, rtol=1e-6, atol=1e-6)
            assert_allclose((v_plus - v_minus) / (2 * step), acc, rtol=1e-4, atol=1e-3)

    def test_default_is_mit_curve(self):
        for s in np.linspace(0, 1, 11):
            a = swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION)
            b = swing_reference(P0, PF, HEIGHT, np.full(4, s), DURATION, rise_fraction=0.5)
            for x, y in zip(a, b):
                assert_allclose(x, y, atol=0)


class TestReachDown(unittest.TestCase):
    def test_straight_down_at_speed(self):
        from quad_drake.control.swing_trajectory import reach_down

        p, v, a = reach_down(P0, 0.3)
        assert_allclose(p[:, :2], P0[:, :2], atol=0)
        self.assertTrue(np.all(p[:, 2] < P0[:, 2]))
        assert_allclose(v, np.tile([0.0, 0.0, -0.3], (4, 1)), atol=0)
        assert_allclose(a, 0.0, atol=0)

    def test_holds_the_xy_where_the_reach_began(self):
        """A foot that drifted keeps being pulled back over the point where it began."""
        from quad_drake.control.swing_trajectory import reach_down

        start_xy = P0[:, :2] + 0.03
        p, v, _ = reach_down(P0, 0.3, hold_xy=start_xy)
        assert_allclose(p[:, :2], start_xy, atol=0)
        self.assertTrue(np.all(p[:, 2] < P0[:, 2]))
        assert_allclose(v[:, :2], 0.0, atol=0)
