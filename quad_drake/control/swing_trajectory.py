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

from quad_drake.common.compiled import kernel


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
    p0, pf = np.broadcast_arrays(np.asarray(p0, dtype=float), np.asarray(pf, dtype=float))
    shape = p0.shape[:-1]
    rows = [
        np.ascontiguousarray(np.broadcast_to(np.asarray(value, dtype=float), shape).reshape(-1))
        for value in (height, s, duration, lift_fraction)
    ]
    p, v, a = swing_rows(
        np.ascontiguousarray(p0.reshape(-1, 3)),
        np.ascontiguousarray(pf.reshape(-1, 3)),
        *rows,
        float(rise_fraction),
    )
    return p.reshape(p0.shape), v.reshape(p0.shape), a.reshape(p0.shape)


@kernel
def _rest_to_rest(s, start, span):
    """(b, db/ds, d2b/ds2) of the cubic b = 3u^2 - 2u^3 (Bezier 0, 0, 1, 1) over s in
    [start, start + span] (u = (s - start) / span), constant outside it."""
    u = min(max((s - start) / span, 0.0), 1.0)
    b = 3 * u**2 - 2 * u**3
    if s > start and s < start + span:
        return b, (6 * u - 6 * u**2) / span, (6 - 12 * u) / span**2
    return b, 0.0, 0.0


@kernel
def swing_rows(p0, pf, height, s, duration, lift_fraction, rise_fraction):
    """swing_reference for rows of feet: p0, pf (L x 3), height, s, duration, lift_fraction
    (L), rise_fraction (scalar); returns (p, v, a), L x 3 each."""
    count = p0.shape[0]
    position = np.empty((count, 3))
    velocity = np.empty((count, 3))
    acceleration = np.empty((count, 3))
    for row in range(count):
        progress = min(max(s[row], 0.0), 1.0)
        T = duration[row]
        lift = lift_fraction[row]
        b, db, ddb = _rest_to_rest(progress, lift, 1.0 - 2.0 * lift)
        for k in range(2):
            delta = pf[row, k] - p0[row, k]
            position[row, k] = p0[row, k] + b * delta
            velocity[row, k] = (db / T) * delta
            acceleration[row, k] = (ddb / T**2) * delta
        apex = max(p0[row, 2], pf[row, 2]) + height[row]
        if progress < 0.5:
            bz, dbz, ddbz = _rest_to_rest(progress, 0.0, rise_fraction)
            start, end = p0[row, 2], apex
        else:
            bz, dbz, ddbz = _rest_to_rest(progress, 1.0 - rise_fraction, rise_fraction)
            start, end = apex, pf[row, 2]
        position[row, 2] = start + bz * (end - start)
        velocity[row, 2] = dbz / T * (end - start)
        acceleration[row, 2] = ddbz / T**2 * (end - start)
    return position, velocity, acceleration


def reach_down(p_WF, speed: float, hold_xy=None):
    """(p, v, a) references (each (..., 3)) for feet reaching for a contact they did not
    find (paper 3.5): straight down at `speed` [m/s] (the position reference a tenth of a
    second below the foot, so the impedance pushes with ~speed), over hold_xy (..., 2:
    where the reach began; else where the feet are, which lets them drift)."""
    p_WF = np.asarray(p_WF, dtype=float)
    hold = p_WF[..., :2] if hold_xy is None else np.broadcast_to(hold_xy, p_WF[..., :2].shape)
    p, v, a = reach_rows(
        np.ascontiguousarray(p_WF.reshape(-1, 3)),
        float(speed),
        np.ascontiguousarray(hold, dtype=float).reshape(-1, 2),
    )
    return p.reshape(p_WF.shape), v.reshape(p_WF.shape), a.reshape(p_WF.shape)


@kernel
def reach_rows(p_WF, speed, hold_xy):
    """reach_down for rows of feet: p_WF (L x 3), hold_xy (L x 2)."""
    position = p_WF.copy()
    position[:, 0:2] = hold_xy
    velocity = np.zeros_like(p_WF)
    for row in range(p_WF.shape[0]):
        position[row, 2] -= 0.1 * speed
        velocity[row, 2] = -speed
    return position, velocity, np.zeros_like(p_WF)
