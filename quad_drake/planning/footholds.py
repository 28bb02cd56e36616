"""Footholds as pure functions of the body's state, the command and the elevation map, for
the footstep planner (``footstep_planner.FootstepPlanner`` holds their parameters and state):
the Raibert footholds of paper equation (10) (``raibert_footholds``), follow the leader for
a blind robot's hind feet (``follow_the_leader``, ``LEADER_OF``), the map-based foothold
adaptation of paper Fig. 7 (``adapt_footholds``), the swing apex that keeps a foot clear of
the mapped cells on its way (``path_clearance``) and the distance from a swing's lift-off
point to a mapped riser ahead (``riser_distance``). No LeafSystem, no state.

Footholds by the Raibert heuristic, paper equation (10), as in MIT's convex MPC:

    p_f = p_hip(t_td) + (dt_stance / 2) v + k (v - v_des) + 0.5 sqrt(h / g) (v x w_des)

p_hip(t_td) is the hip's position when the foot will touch down: the hip offset rotated by
the yaw the body will have turned (yaw rate w_z) and moved by the commanded velocity over
the remaining swing. The step is clamped to a fraction of the leg's reach (from the model)
around the hip. The footholds' heights are the planner's (its module docstring).

Follow the leader (`follow_the_leader`, ours, not the paper's): a blind robot's front feet
find the terrain, and every place a front foot stood is a known good foothold. A hind foot
in swing whose Raibert point lies within snap_radius (the planner's SNAP_RADIUS) of one of
the last few touchdowns of the front foot on its side steps there instead (x, y and z). On
stairs this keeps the hind feet off the step noses and tells them the tread's height, which
the mean of the stance feet (one foot a step higher) gets wrong by half a riser.

Foothold adaptation (perception, F5, paper Fig. 7): a swing leg's Raibert point moves to
the nearest steppable map cell within radius (terrain_map.nearest_steppable: off step
edges, onto flat cells), its height is the map's (`adapt_footholds`), and its swing apex
clears the highest known cell on the straight line from the foot's lift-off point to the
foothold by clearance (`path_clearance`).
"""

import numpy as np

from quad_drake.common.compiled import kernel
from quad_drake.terrain.terrain_map import highest_near, nearest_steppable

GRAVITY = 9.81


def raibert_footholds(
    *,
    p_BH_shoulders,
    p_WB,
    yaw,
    v_WB,
    command,
    swing_remaining,
    stance_duration,
    height,
    params,
    max_step,
):
    """Footholds p_WF (4x3) in world for every leg (used for the ones in swing).

    p_BH_shoulders: hip positions with the lateral thigh offset, in B (4x3).
    command: [vx, vy, wz] in the yaw frame. swing_remaining, stance_duration: per leg [s].
    """
    return _raibert_rows(
        np.ascontiguousarray(p_BH_shoulders, dtype=float),
        np.ascontiguousarray(p_WB, dtype=float),
        float(yaw),
        np.ascontiguousarray(v_WB, dtype=float),
        np.ascontiguousarray(command, dtype=float),
        np.ascontiguousarray(swing_remaining, dtype=float),
        np.ascontiguousarray(stance_duration, dtype=float),
        float(height),
        float(params.velocity_gain),
        float(max_step),
    )


@kernel
def _raibert_rows(
    p_BH_shoulders,
    p_WB,
    yaw,
    v_WB,
    command,
    swing_remaining,
    stance_duration,
    height,
    velocity_gain,
    max_step,
):
    """raibert_footholds' math, leg by leg."""
    c, s = np.cos(yaw), np.sin(yaw)
    v_desired_x = c * command[0] - s * command[1]
    v_desired_y = s * command[0] + c * command[1]
    vx, vy = v_WB[0], v_WB[1]
    # The centrifugal term 0.5 sqrt(h/g) (v x w_des), w_des = [0, 0, wz]: (vy wz, -vx wz).
    centrifugal = 0.5 * np.sqrt(max(height, 0.05) / GRAVITY) * command[2]
    footholds = np.zeros((4, 3))
    for leg in range(4):
        remaining = swing_remaining[leg]
        # Hips at touchdown: moved by the commanded velocity, turned by the yaw rate.
        yaw_touchdown = yaw + command[2] * remaining
        ct, st = np.cos(yaw_touchdown), np.sin(yaw_touchdown)
        x, y = p_BH_shoulders[leg, 0], p_BH_shoulders[leg, 1]
        hip_x = p_WB[0] + remaining * v_desired_x + (ct * x - st * y)
        hip_y = p_WB[1] + remaining * v_desired_y + (st * x + ct * y)
        half_stance = stance_duration[leg] / 2
        step_x = half_stance * vx + velocity_gain * (vx - v_desired_x) + centrifugal * vy
        step_y = half_stance * vy + velocity_gain * (vy - v_desired_y) - centrifugal * vx
        length = np.sqrt(step_x**2 + step_y**2)
        scale = min(1.0, max_step / max(length, 1e-12))
        footholds[leg, 0] = hip_x + step_x * scale
        footholds[leg, 1] = hip_y + step_y * scale
    return footholds


# Which front leg leads each hind leg (same side): FR, FL, RR, RL.
LEADER_OF = {2: 0, 3: 1}


def follow_the_leader(footholds, leader_points, swing, *, snap_radius):
    """(footholds, snapped): footholds (4x3) with each hind leg in `swing` whose Raibert
    point is within snap_radius (horizontally) of one of its leader's touchdown points
    (leader_points[leg]: K x 3, rows of NaN unused) moved onto the nearest of them (a new
    array), and which legs were (4 bools)."""
    result = np.array(footholds, dtype=float)
    snapped = np.zeros(4, dtype=bool)
    for hind, points in leader_points.items():
        if not swing[hind]:
            continue
        points = np.asarray(points, dtype=float)
        points = points[np.isfinite(points[:, 0])]
        if points.size == 0:
            continue
        distance = np.hypot(*(points[:, :2] - result[hind, :2]).T)
        nearest = int(np.argmin(distance))
        if distance[nearest] <= snap_radius:
            result[hind] = points[nearest]
            snapped[hind] = True
    return result, snapped


def adapt_footholds(
    terrain,
    footholds,
    swing,
    *,
    radius,
    foot_radius=0.0,
    latched_heights=None,
    height_tolerance=0.03,
):
    """Footholds (4x3, foot centres) with each swing leg's moved to the nearest steppable
    cell of the terrain map within radius, foot_radius above the map's height. Where none
    is found the foothold stays, at the highest known height under the foot there (a wrong
    height is worse than a step edge: the swing would end in the air or in the riser).
    latched_heights (4, NaN = none): a leg with one keeps to cells within height_tolerance
    of it (its tread), or, finding none, to that height."""
    result = np.array(footholds, dtype=float)
    cells_xy, cells_height = terrain.steppable_cells()
    latched = np.full(4, np.nan) if latched_heights is None else np.asarray(latched_heights)
    for leg in np.flatnonzero(swing):
        candidates_xy, candidates_height = cells_xy, cells_height
        if np.isfinite(latched[leg]):
            same = np.abs(cells_height + foot_radius - latched[leg]) < height_tolerance
            candidates_xy, candidates_height = cells_xy[same], cells_height[same]
        found = nearest_steppable(candidates_xy, result[leg, :2], radius)
        if found is not None:
            result[leg] = [*candidates_xy[found], candidates_height[found] + foot_radius]
            continue
        height = (
            latched[leg] - foot_radius
            if np.isfinite(latched[leg])
            else highest_near(terrain, result[leg, :2], foot_radius + terrain.params.resolution)
        )
        if np.isfinite(height):
            result[leg, 2] = height + foot_radius
    return result


def _heights_along(terrain, start, end, samples: int):
    """(start, end as N x 3, s (samples), map heights (N x samples, NaN unknown)) on the
    straight segments start -> end."""
    start = np.asarray(start, dtype=float).reshape(-1, 3)
    end = np.asarray(end, dtype=float).reshape(-1, 3)
    s = np.linspace(0.0, 1.0, samples)
    path = start[:, None, :2] + s[None, :, None] * (end - start)[:, None, :2]
    return start, end, s, terrain.height_at(path)


def path_clearance(terrain, start, end, clearance, samples: int = 12, foot_radius=0.0):
    """Per leg, the swing apex above the higher end point (foot centres) that keeps the
    foot `clearance` above the highest known map cell on the segment start -> end."""
    start, end, _, heights = _heights_along(terrain, start, end, samples)
    highest = np.max(np.where(np.isfinite(heights), heights, -np.inf), axis=1)
    ends = np.maximum(start[:, 2], end[:, 2])
    return np.maximum(highest + foot_radius - ends, 0.0) + clearance


def path_guessed(terrain, start, end, samples: int = 12) -> np.ndarray:
    """Per leg, whether the straight segment start -> end (N x 3) crosses a cell the map
    only guesses (terrain_map.GUESSED_VARIANCE): a swing into what the map does not know."""
    start = np.asarray(start, dtype=float).reshape(-1, 3)
    end = np.asarray(end, dtype=float).reshape(-1, 3)
    s = np.linspace(0.0, 1.0, samples)
    path = start[:, None, :2] + s[None, :, None] * (end - start)[:, None, :2]
    return terrain.guessed_at(path).any(axis=1)


def riser_distance(terrain, start, end, *, samples: int = 16, foot_radius=0.0, threshold=0.03):
    """Per leg, the horizontal distance [m] from the lift-off point (foot centres) to the
    first point of the segment start -> end where the map rises more than threshold [m]
    above it (inf where it does not): a riser that close ahead, MIT's curve (forward while
    rising) would clip, so the swing should rise before it moves. (Farther away the curve
    clears it, and lifting first from there only folds the knee.)"""
    start, end, s, heights = _heights_along(terrain, start, end, samples)
    heights = heights + foot_radius
    length = np.linalg.norm((end - start)[:, :2], axis=1)
    rises = np.isfinite(heights) & (heights - start[:, 2:3] > threshold)
    along = np.where(rises, s[None, :] * length[:, None], np.inf)
    return along.min(axis=1)
