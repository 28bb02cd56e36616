"""The swing foot trajectory of section 3.7: three points, lift-off p0, apex, foothold pf.

Horizontal: a cubic Bezier with control points p0, p0, pf, pf (starts and ends at rest),
optionally delayed at each end by `lift_fraction` of the swing.
Vertical: cubic rest-to-rest segments z0 -> apex over s in [0, r], a plateau at the apex,
apex -> zf over [1 - r, 1], with the apex h_swing above the higher of z0 and zf and r the
`rise_fraction` (0.5, the default, is MIT's three-point curve: apex at s = 0.5, no
plateau). Vectorised over legs; s in [0, 1] is the swing progress and T the swing
duration, so velocities are d/dt = (1/T) d/ds.

Why the plateau: blind on stairs the foothold's height is unknown, so the foot must be at
the apex before it moves over a riser it cannot see and must have finished moving forward
before it comes down on a tread (else it lands on the step's nose). A short rise, the
horizontal motion at the apex, and a vertical descent (lift_fraction >= rise_fraction)
do exactly that.
"""

import numpy as np


def _cubic_rest_to_rest(s):
    """b(s) = 3s^2 - 2s^3 (Bezier 0, 0, 1, 1) and its first two s-derivatives."""
    return 3 * s**2 - 2 * s**3, 6 * s - 6 * s**2, 6 - 12 * s


def _segment(s, start, span):
    """(b, db/ds, d2b/ds2) of the rest-to-rest cubic over s in [start, start + span],
    constant outside it."""
    local = np.clip((s - start) / span, 0.0, 1.0)
    b, db, ddb = _cubic_rest_to_rest(local)
    inside = (s > start) & (s < start + span)
    return b, np.where(inside, db / span, 0.0), np.where(inside, ddb / span**2, 0.0)


def swing_reference(
    p0, pf, height, s, duration, *, lift_fraction: float = 0.0, rise_fraction: float = 0.5
):
    """(p, v, a) of the swing foot, each (..., 3), world frame.

    p0, pf: lift-off and foothold (..., 3); height: apex above max(z0, zf);
    s: progress in [0, 1]; duration: swing time [s] (> 0).
    lift_fraction: the horizontal motion waits this fraction of the swing at each end, so
    the foot leaves and reaches the ground vertically (0 = the plain Bezier).
    rise_fraction: in (0, 0.5], the fraction of the swing the foot takes to rise to the
    apex (and to come down from it); 0.5 = no plateau.
    """
    p0 = np.asarray(p0, dtype=float)
    pf = np.asarray(pf, dtype=float)
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    duration = np.asarray(duration, dtype=float)
    b, db, ddb = _segment(s, lift_fraction, 1.0 - 2.0 * np.asarray(lift_fraction))
    position = p0 + b[..., None] * (pf - p0)
    velocity = (db / duration)[..., None] * (pf - p0)
    acceleration = (ddb / duration**2)[..., None] * (pf - p0)
    apex = np.maximum(p0[..., 2], pf[..., 2]) + height
    rising = s < 0.5
    bz, dbz, ddbz = _segment(s, np.where(rising, 0.0, 1.0 - rise_fraction), rise_fraction)
    start = np.where(rising, p0[..., 2], apex)
    end = np.where(rising, apex, pf[..., 2])
    position[..., 2] = start + bz * (end - start)
    velocity[..., 2] = dbz / duration * (end - start)
    acceleration[..., 2] = ddbz / duration**2 * (end - start)
    return position, velocity, acceleration


def reach_down(p_WF, speed: float, hold_xy=None):
    """(p, v, a) references (each (..., 3)) for feet reaching for a contact they did not
    find (paper 3.5): straight down at `speed` [m/s] (the position reference a tenth of a
    second below the foot, so the impedance pushes with ~speed), over hold_xy (..., 2:
    where the reach began; else where the feet are, which lets them drift)."""
    p_WF = np.asarray(p_WF, dtype=float)
    position = p_WF.copy()
    if hold_xy is not None:
        position[..., :2] = hold_xy
    position[..., 2] -= 0.1 * speed
    velocity = np.zeros_like(p_WF)
    velocity[..., 2] = -speed
    return position, velocity, np.zeros_like(p_WF)


def latch_liftoff(liftoff_previous, p_WF, stance, was_stance) -> np.ndarray:
    """The swing start points (4x3): a leg in stance, or in stance at the previous tick (it
    is lifting off now), starts from where its foot is; a leg in swing keeps its point."""
    return np.where((np.asarray(stance) | np.asarray(was_stance))[:, None], p_WF, liftoff_previous)
