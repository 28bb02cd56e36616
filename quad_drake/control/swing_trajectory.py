"""The swing foot trajectory of section 3.7: three points, lift-off p0, apex, foothold pf.

Horizontal: a cubic Bezier with control points p0, p0, pf, pf (starts and ends at rest).
Vertical: two cubic Bezier halves through z0 -> apex (at s = 0.5, at rest) -> zf, with the
apex h_swing above the higher of z0 and zf. Vectorised over legs; s in [0, 1] is the swing
progress and T the swing duration, so velocities are d/dt = (1/T) d/ds.
"""

import numpy as np


def _cubic_rest_to_rest(s):
    """b(s) = 3s^2 - 2s^3 (Bezier 0, 0, 1, 1) and its first two s-derivatives."""
    return 3 * s**2 - 2 * s**3, 6 * s - 6 * s**2, 6 - 12 * s


def swing_reference(p0, pf, height, s, duration, *, lift_fraction: float = 0.0):
    """(p, v, a) of the swing foot, each (..., 3), world frame.

    p0, pf: lift-off and foothold (..., 3); height: apex above max(z0, zf);
    s: progress in [0, 1]; duration: swing time [s] (> 0).
    lift_fraction: the horizontal motion waits this fraction of the swing at each end, so
    the foot leaves and reaches the ground vertically (clears a riser it lifts off next to;
    0 = the plain Bezier).
    """
    p0 = np.asarray(p0, dtype=float)
    pf = np.asarray(pf, dtype=float)
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    duration = np.asarray(duration, dtype=float)
    span = 1.0 - 2.0 * lift_fraction
    horizontal = np.clip((s - lift_fraction) / span, 0.0, 1.0)
    moving = (s > lift_fraction) & (s < 1.0 - lift_fraction)
    b, db, ddb = _cubic_rest_to_rest(horizontal)
    db = np.where(moving, db / span, 0.0)
    ddb = np.where(moving, ddb / span**2, 0.0)
    position = p0 + b[..., None] * (pf - p0)
    velocity = (db / duration)[..., None] * (pf - p0)
    acceleration = (ddb / duration**2)[..., None] * (pf - p0)
    apex = np.maximum(p0[..., 2], pf[..., 2]) + height
    rising = s < 0.5
    local = np.where(rising, 2 * s, 2 * s - 1)
    bz, dbz, ddbz = _cubic_rest_to_rest(local)
    start = np.where(rising, p0[..., 2], apex)
    end = np.where(rising, apex, pf[..., 2])
    position[..., 2] = start + bz * (end - start)
    velocity[..., 2] = 2 * dbz / duration * (end - start)
    acceleration[..., 2] = 4 * ddbz / duration**2 * (end - start)
    return position, velocity, acceleration


def latch_liftoff(liftoff_previous, p_WF, stance, was_stance) -> np.ndarray:
    """The swing start points (4x3): a leg in stance, or in stance at the previous tick (it
    is lifting off now), starts from where its foot is; a leg in swing keeps its point."""
    return np.where((np.asarray(stance) | np.asarray(was_stance))[:, None], p_WF,
                    liftoff_previous)
