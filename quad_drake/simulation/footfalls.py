"""Where the feet came down on a flight of stairs: every touchdown, against the noses.

A footfall is a tick at which the controller's contact detector turns a foot's contact on
(what the controller reacts to, not the plant's ground truth). Each is placed against the
riser nearest the foot's centre p_WF along the flight, as

    u_nose: the centre's distance from the riser's plane along the flight, > 0 on the upper
        tread's side (climbing: past the riser; descending: before it);
    sole_above_ground: the sole (the centre less the foot radius r) above the terrain under
        the centre;

and classified (r the foot radius, `tolerance` the slack on heights):

    nose        -r < u_nose < r and the sole within [upper - r - tolerance, upper + tolerance]:
                the sphere rests on the nose's corner (its centre over the corner or just
                off it), where the contact normal tilts and a loaded foot can roll off;
    riser_face  -r - tolerance <= u_nose <= 0 and the sole between lower + tolerance and
                upper - r - tolerance: the foot is against the riser's face below the nose
                (a stumble, or a touchdown that will slide down it);
    tread       anything else.

Why: a blind foot cannot see a nose, and counting these per run says whether a change
moved the feet off the noses or only changed how the robot survives them.
"""

import dataclasses

import numpy as np

from quad_drake.robot.model import LEG_NAMES

FOOTFALL_KINDS = ("tread", "nose", "riser_face")


@dataclasses.dataclass
class Footfall:
    time: float
    leg: str
    kind: str
    riser: int  # index of the nearest riser along the flight (0 = first)
    u_nose: float  # [m], see the module docstring
    sole_above_ground: float  # [m]


def touchdown_ticks(contact) -> list:
    """(tick, leg) of every rising edge of contact (N x 4, 1 = contact); a foot in contact
    at the first tick has not touched down then."""
    contact = np.asarray(contact) > 0.5
    rising = contact[1:] & ~contact[:-1]
    ticks, legs = np.nonzero(rising)
    return [(int(tick) + 1, int(leg)) for tick, leg in zip(ticks, legs)]


def classify_footfall(stairs, p_WF, foot_radius: float, tolerance: float = 0.01):
    """(kind, riser, u_nose, sole_above_ground) of a foot centred at p_WF (3) on `stairs`
    (terrains.Stairs); see the module docstring."""
    u, _ = stairs.to_stairs_frame(p_WF[0], p_WF[1])
    edges = stairs.edges_u()
    levels = stairs.levels()
    riser = int(np.argmin(np.abs(edges - u)))
    before, after = levels[riser], levels[riser + 1]
    upper, lower = max(before, after), min(before, after)
    # Positive towards the upper tread.
    u_nose = float(u - edges[riser]) * (1.0 if after >= before else -1.0)
    sole = float(p_WF[2]) - foot_radius
    sole_above_ground = sole - float(stairs.height_at(p_WF[0], p_WF[1]))
    r = foot_radius
    if -r < u_nose < r and upper - r - tolerance <= sole <= upper + tolerance:
        kind = "nose"
    elif -r - tolerance <= u_nose <= 0.0 and lower + tolerance < sole < upper - r - tolerance:
        kind = "riser_face"
    else:
        kind = "tread"
    return kind, riser, u_nose, sole_above_ground


def footfalls(stairs, times, p_WF, contact, foot_radius: float, tolerance: float = 0.01):
    """Every footfall of a run, in time order. times (N), p_WF (N x 4 x 3, foot centres,
    world), contact (N x 4, the detector's)."""
    result = []
    for tick, leg in touchdown_ticks(contact):
        kind, riser, u_nose, sole = classify_footfall(
            stairs, p_WF[tick, leg], foot_radius, tolerance
        )
        result.append(
            Footfall(
                time=float(times[tick]),
                leg=LEG_NAMES[leg],
                kind=kind,
                riser=riser,
                u_nose=u_nose,
                sole_above_ground=sole,
            )
        )
    return result
