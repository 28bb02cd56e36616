"""Local walking plane from the last foot contacts (paper eq. 6), the body height above it
(section 3.2) and the pitch / roll references that keep the body parallel to it (eq. 7-8);
``walking_plane_reference`` adds the velocity heuristics on those angles (section 3.3,
``pitch_roll_heuristics``).

Pure numpy functions; no LeafSystem (``body_reference`` calls them). The only state they need
is the 4x3 array of last contact points, which lives in the caller's Context.

Plane representation
--------------------
A plane is ``(normal, offset)``: the points X with ``normal . X = offset``, ``normal`` a unit
vector pointing up-ish (towards the side the body is on). The signed height of a point P
above the plane along the normal is ``normal . P - offset``; for a plane expressed in the
body frame, the body origin's height is ``-offset``.

The paper writes the plane as ``n . X = 1`` and fits it by ``n = (phi^T phi)^-1 phi^T b``
(eq. 6, ``phi`` the 4x3 contact points, ``b`` ones). That form cannot represent a plane
through the origin (``n`` would be infinite), is ill-conditioned when the feet are nearly
coplanar with the frame origin, and minimises ``|n|^2 sum(distance^2)``, which biases the
fit towards planes far from the origin. ``fit_walking_plane`` instead fits a total-least-
squares plane (the centroid and the singular vector of least variance of the centred
points). For four exactly coplanar points both give the same plane; the paper's ``n`` is
``normal / offset`` (``paper_normal``; it points from the origin towards the plane, i.e.
*down* when the body is above the feet), and ``paper_plane_normal`` is eq. 6 literally, kept
for comparison and tests.

Total least squares is invariant under rigid motions: fitting the points expressed in the
body frame B (as the paper does) and rotating the result to the world
(``plane_in_world``) gives exactly the plane fitted to the world-frame points. So the
integrator may fit the world-frame points directly (up = world +z), which makes the tilt
check meaningful (against gravity rather than against a possibly tilted body).

Contact history (the "last four contact points")
------------------------------------------------
One slot per leg, in the order FR, FL, RR, RL: the last contact point of each leg. For a
trot or a walk these are the four most recent contacts. The paper keeps the past points in
the body frame and moves them with the body's displacement; storing them in world
(``p_WF`` at contact) and re-expressing them in the current body frame
(``contact_points_in_body``, ``X_B = X_WB^-1 p_W``) is the same thing, because
``X_WB(t2)^-1 X_WB(t1) X_B(t1) = X_WB(t2)^-1 p_W``: both use the same estimated body motion.
Initialise the slots with the feet's positions when standing (all four in contact).

Sign conventions (this project: Drake RollPitchYaw, R_WB = Rz(yaw) Ry(pitch) Rx(roll))
-------------------------------------------------------------------------------------
Positive pitch is nose DOWN (Ry rotates the body +x towards world -z); positive roll is the
left side (+y) UP. The angles below are the *absolute* roll and pitch references, so the
normal must be expressed in the yaw-aligned frame Y (R_WY = Rz(yaw), ``normal_in_yaw_frame``),
not in the body frame: a body-frame normal gives the attitude of the plane *relative to the
current body*, which as an absolute reference would pull a tilted body back to level.

With ``u`` the up-pointing unit normal in Y and the paper's normal ``n`` pointing down
(``n = -|n| u``, from eq. 6 with the feet below the body origin):

    eq. 7: pitch* = arccos(n_x / |n|) - pi/2 = arccos(-u_x) - pi/2 =  arcsin(u_x)
    eq. 8: roll*  = -arccos(n_y / |n|) + pi/2 = arccos(u_y) - pi/2 = -arcsin(u_y)

A plane rising along +x by alpha has u = (-sin alpha, 0, cos alpha): pitch* = -alpha, which
in Drake's convention is nose UP by alpha; the body x axis Ry(-alpha) e_x = (cos alpha, 0,
sin alpha) lies in the plane. A plane rising to +y (left) by beta has u = (0, -sin beta,
cos beta): roll* = +beta, left side up, body y axis (0, cos beta, sin beta) in the plane.
So eq. 7-8 *with the paper's downward n* already give Drake's signs (the paper uses the same
Rz Ry Rx convention, eq. 3); plugging an up-pointing normal into eq. 7-8 verbatim would flip
both signs (nose down on stairs). ``pitch_roll_from_normal`` accepts either orientation of
the normal (it flips it to point up) and returns Drake-convention angles.

Eq. 7 uses arcsin(u_x); the pitch whose body z axis is exactly u is atan2(u_x, u_z) (the z
column of Ry(pitch) Rx(roll) is (sin p cos r, -sin r, cos p cos r)). They agree for a pure
pitch slope and differ at second order (0.04 deg for 10 deg pitch with 5 deg roll);
``exact=True`` selects the latter.

Height reference
----------------
``desired_height_W`` gives the world z of a point P (base origin or COM) at a given world xy
such that P is ``height`` above the plane along its normal (legs perpendicular to a body kept
parallel to the plane): ``z* = (offset_W + height - u_x x - u_y y) / u_z``;
``along_normal=False`` gives ``height`` vertically above the plane instead. The reference is
step-constant: it jumps when a slot is updated, so the caller may smooth it.

Integrator recipe (``walking_plane_reference`` does all of it)::

    points_W = update_contact_points(points_W, p_WF, contact)    # state, 12 numbers
    fit = fit_walking_plane(points_W)                             # world frame, up = +z
    z_star = desired_height_W(fit.normal, fit.offset, p_WC[:2], h_star)
    pitch, roll = pitch_roll_from_normal(normal_in_yaw_frame(fit.normal, yaw))
    pitch, roll = pitch + dpitch, roll + droll   # velocity_heuristics(command[:2], ...)

If the fit is degenerate (``fit.valid`` false: fewer than three finite points, collinear
points, or a plane steeper than ``max_tilt``), the fit falls back to the level plane through
the points' mean, so the reference becomes "h* above the mean foot height, level".
"""

import math
from typing import NamedTuple

import numpy as np

from quad_drake.common.compiled import kernel
from quad_drake.common.small_linalg import matmul_at, symmetric_eigen
from quad_drake.planning.pitch_roll_heuristics import PitchRoll, PitchRollHeuristics

LEG_NAMES = ("FR", "FL", "RR", "RL")
NUM_LEGS = len(LEG_NAMES)

DEFAULT_MIN_SPREAD = 0.01
DEFAULT_MAX_TILT = math.radians(60.0)


class PlaneFit(NamedTuple):
    """normal: unit (3,), pointing to the ``up`` side; offset: normal . X = offset on the
    plane (in the frame of the fitted points); valid: False for a degenerate fit, in which
    case (normal, offset) is the fallback level plane (normal = up) through the points'
    mean."""

    normal: np.ndarray
    offset: float
    valid: bool


class WalkingPlaneReference(NamedTuple):
    """height: world z of the reference point; pitch, roll: Drake RollPitchYaw references
    [rad] including the heuristics when given; valid: the plane fit was not degenerate;
    normal_W, offset_W: the plane used (world frame)."""

    height: float
    pitch: float
    roll: float
    valid: bool
    normal_W: np.ndarray
    offset_W: float


def _as_points(points) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points: expected an (n, 3) array, got shape {points.shape}")
    return points


def _unit(vector, name: str) -> np.ndarray:
    vector = np.asarray(vector, dtype=float).reshape(3)
    length = float(np.linalg.norm(vector))
    if not np.isfinite(length) or length < 1e-12:
        raise ValueError(f"{name}: must be a finite non-zero 3-vector")
    return vector / length


# --------------------------------------------------------------------------- plane fit


def fit_walking_plane(
    points,
    *,
    up=(0.0, 0.0, 1.0),
    min_spread: float = DEFAULT_MIN_SPREAD,
    max_tilt: float = DEFAULT_MAX_TILT,
) -> PlaneFit:
    """Total-least-squares plane through n >= 3 points (rows of an n x 3 array, any frame).

    up: the direction (same frame as the points) the normal is oriented towards; world +z
    for world points, R_WB^T e_z for body-frame points. Rows with a NaN/inf are ignored.
    The fit is flagged degenerate (valid=False, level fallback) when fewer than three finite
    points remain, when the points' RMS distance from their best-fit line is below
    min_spread [m] (collinear or coincident feet), or when the normal is more than max_tilt
    [rad] from up (a wall-like fit; the default 60 deg is the fall criterion)."""
    points = _as_points(points)
    up = _unit(up, "up")
    finite = np.ascontiguousarray(points[np.all(np.isfinite(points), axis=1)])
    if len(finite) == 0:
        return PlaneFit(up.copy(), 0.0, False)
    normal, offset, valid = _plane_through(finite, up, float(min_spread), float(max_tilt))
    return PlaneFit(normal, offset, valid)


@kernel
def _plane_through(points, up, min_spread, max_tilt):
    """fit_walking_plane's (normal, offset, valid) for finite points (n >= 1 rows): the
    normal is the scatter matrix's eigenvector of the smallest eigenvalue (the SVD's last
    right singular vector), the spread its middle eigenvalue's root over sqrt(n)."""
    count = points.shape[0]
    centroid = np.zeros(3)
    for row in range(count):
        centroid += points[row]
    centroid /= count
    fallback_offset = up[0] * centroid[0] + up[1] * centroid[1] + up[2] * centroid[2]
    if count < 3:
        return up.copy(), fallback_offset, False
    centred = points - centroid
    eigenvalues, vectors = symmetric_eigen(matmul_at(centred, centred))
    if np.sqrt(max(eigenvalues[1], 0.0)) / np.sqrt(count) < min_spread:
        return up.copy(), fallback_offset, False
    normal = vectors[:, 0].copy()
    alignment = normal[0] * up[0] + normal[1] * up[1] + normal[2] * up[2]
    if alignment < 0:
        normal = -normal
        alignment = -alignment
    if alignment < np.cos(max_tilt):
        return up.copy(), fallback_offset, False
    return normal, normal[0] * centroid[0] + normal[1] * centroid[1] + normal[2] * centroid[2], True


def paper_plane_normal(points) -> np.ndarray:
    """Eq. 6 verbatim: n = (phi^T phi)^-1 phi^T b, b = ones, for the plane n . X = 1 (solved
    by least squares). n points from the frame origin towards the plane (down for feet
    below the body). Ill-conditioned for a plane through or near the origin; for comparison
    only, use ``fit_walking_plane``."""
    phi = _as_points(points)
    n, *_ = np.linalg.lstsq(phi, np.ones(len(phi)), rcond=None)
    return n


def paper_normal(normal, offset: float) -> np.ndarray:
    """The paper's n (n . X = 1) of the plane normal . X = offset: normal / offset.
    Raises ValueError for a plane through the origin, which that form cannot represent."""
    if abs(offset) < 1e-9:
        raise ValueError("offset: a plane through the origin has no n . X = 1 form")
    return np.asarray(normal, dtype=float) / offset


def plane_from_paper_normal(n, *, up=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, float]:
    """(normal, offset), normal unit and oriented towards up, of the plane n . X = 1."""
    n = np.asarray(n, dtype=float).reshape(3)
    length = float(np.linalg.norm(n))
    normal, offset = n / length, 1.0 / length
    if normal @ np.asarray(up, dtype=float) < 0:
        normal, offset = -normal, -offset
    return normal, offset


def plane_in_world(normal_B, offset_B: float, R_WB, p_WB) -> tuple[np.ndarray, float]:
    """Re-express a plane fitted in frame B in W, given R_WB (3x3) and p_WB: with
    X_W = R_WB X_B + p_WB, normal_W = R_WB normal_B, offset_W = offset_B + normal_W . p_WB."""
    normal_W = np.asarray(R_WB, dtype=float) @ np.asarray(normal_B, dtype=float)
    return normal_W, float(offset_B + normal_W @ np.asarray(p_WB, dtype=float))


# --------------------------------------------------------------------------- height


def body_height_above_plane(normal, offset: float, p=(0.0, 0.0, 0.0)) -> float:
    """Signed distance of the point p (default: the frame origin, i.e. the body origin for
    a body-frame plane, = -offset) above the plane, along the (up-pointing) normal."""
    normal = np.asarray(normal, dtype=float)
    return float((normal @ np.asarray(p, dtype=float) - offset) / np.linalg.norm(normal))


def plane_height_at(normal_W, offset_W: float, xy_W) -> float:
    """World z of the plane at world (x, y)."""
    u = _unit(normal_W, "normal_W")
    if u[2] < 1e-6:
        raise ValueError("normal_W: a vertical plane has no height")
    return float((offset_W - u[0] * xy_W[0] - u[1] * xy_W[1]) / u[2])


def desired_height_W(
    normal_W, offset_W: float, xy_W, height: float, *, along_normal: bool = True
) -> float:
    """World z for a point P at world (x, y) = xy_W[:2] to be ``height`` above the plane
    (world frame): along the normal (default; u . P - offset = height) or vertically."""
    u = _unit(normal_W, "normal_W")
    if u[2] < 1e-6:
        raise ValueError("normal_W: a vertical plane has no height")
    plane_z = (offset_W - u[0] * xy_W[0] - u[1] * xy_W[1]) / u[2]
    return float(plane_z + (height / u[2] if along_normal else height))


def height_reference_shift(
    normal_W, offset_W: float, p_WP, height: float, *, along_normal: bool = True
) -> float:
    """How far [m] the point P (currently at p_WP, world) must move along world +z to be
    ``height`` above the plane: desired_height_W(...) - p_WP[2]. Positive: rise."""
    return desired_height_W(normal_W, offset_W, p_WP, height, along_normal=along_normal) - float(
        p_WP[2]
    )


# --------------------------------------------------------------------------- pitch / roll


def normal_in_yaw_frame(normal_W, yaw: float) -> np.ndarray:
    """Rz(yaw)^T normal_W: the normal in the yaw-aligned frame Y (x along the heading)."""
    c, s = math.cos(yaw), math.sin(yaw)
    n = np.asarray(normal_W, dtype=float)
    return np.array([c * n[0] + s * n[1], -s * n[0] + c * n[1], n[2]])


def pitch_roll_from_normal(normal_Y, *, exact: bool = False) -> PitchRoll:
    """Pitch and roll references (eq. 7-8) that put the body parallel to the plane, in
    Drake's RollPitchYaw convention (see the module docstring for the derivation).

    normal_Y: the plane's normal in the yaw-aligned frame (or in world when yaw = 0),
    either orientation (the paper's downward n or an upward normal; it is flipped to point
    up). exact=False: eq. 7-8 (pitch = arcsin(u_x)); exact=True: pitch = atan2(u_x, u_z) so
    that Rz(yaw) Ry(pitch) Rx(roll) has its z axis exactly along u. Roll is -arcsin(u_y)
    in both."""
    u = _unit(normal_Y, "normal_Y")
    if u[2] < 0:
        u = -u
    n = -u  # the paper's orientation: from the body origin towards the plane below it
    roll = -math.acos(min(1.0, max(-1.0, n[1]))) + math.pi / 2  # eq. 8
    if exact:
        pitch = math.atan2(u[0], u[2])
    else:
        pitch = math.acos(min(1.0, max(-1.0, n[0]))) - math.pi / 2  # eq. 7
    return PitchRoll(pitch, roll)


# --------------------------------------------------------------------------- contact history


def record_touchdown(points_W, leg: int, p_WF) -> np.ndarray:
    """The last-contact array (4x3, world, rows FR, FL, RR, RL) with leg's slot set to p_WF
    (a new array; the input is not modified)."""
    points = _as_points(points_W)
    if points.shape[0] != NUM_LEGS:
        raise ValueError(
            f"points_W: expected {NUM_LEGS} rows (FR, FL, RR, RL), got {points.shape[0]}"
        )
    if isinstance(leg, bool) or int(leg) != leg or not 0 <= leg < NUM_LEGS:
        raise ValueError(f"leg: must be an index in 0..{NUM_LEGS - 1}, got {leg!r}")
    updated = points.copy()
    updated[int(leg)] = np.asarray(p_WF, dtype=float).reshape(3)
    return updated


def update_contact_points(points_W, p_WF, contact, previous_contact=None) -> np.ndarray:
    """The last-contact array (4x3, world, rows FR, FL, RR, RL) after one tick.

    p_WF: the feet's current world positions (4x3 or 12, same order); contact: 4 booleans
    (or 0/1). Without previous_contact, every leg in contact has its slot refreshed with its
    current position (a swinging leg keeps its last contact point, i.e. where it lifted
    off). With previous_contact, only the legs touching down (False -> True) are recorded.
    Returns a new array."""
    points = _as_points(points_W)
    if points.shape[0] != NUM_LEGS:
        raise ValueError(
            f"points_W: expected {NUM_LEGS} rows (FR, FL, RR, RL), got {points.shape[0]}"
        )
    feet = np.asarray(p_WF, dtype=float).reshape(NUM_LEGS, 3)
    record = np.asarray(contact).reshape(NUM_LEGS).astype(float) > 0.5
    if previous_contact is not None:
        record &= ~(np.asarray(previous_contact).reshape(NUM_LEGS).astype(float) > 0.5)
    updated = points.copy()
    updated[record] = feet[record]
    return updated


def contact_points_in_body(points_W, R_WB, p_WB) -> np.ndarray:
    """The stored world points re-expressed in the current body frame: rows
    R_WB^T (p_W - p_WB) (equivalent to the paper's moving the past traces with the body;
    for a Drake RigidTransform X_WB pass X_WB.rotation().matrix(), X_WB.translation())."""
    points = _as_points(points_W)
    return (points - np.asarray(p_WB, dtype=float).reshape(3)) @ np.asarray(R_WB, dtype=float)


# --------------------------------------------------------------------------- all together


def walking_plane_reference(
    points_W,
    xy_WP,
    yaw: float,
    height: float,
    *,
    v_desired_Y=None,
    heuristics: PitchRollHeuristics | None = None,
    exact: bool = False,
    along_normal: bool = True,
    min_spread: float = DEFAULT_MIN_SPREAD,
    max_tilt: float = DEFAULT_MAX_TILT,
) -> WalkingPlaneReference:
    """Height, pitch and roll references from the last contact points (world, 4x3).

    xy_WP: world (x, y) of the reference point P (base origin or COM; extra entries are
    ignored); height: h* of P above the plane; yaw: the body's (or desired) yaw. With
    heuristics and v_desired_Y (yaw-frame desired velocity) given, their offsets are added.
    A degenerate fit gives the level plane through the points' mean (valid=False)."""
    fit = fit_walking_plane(points_W, min_spread=min_spread, max_tilt=max_tilt)
    z = desired_height_W(fit.normal, fit.offset, xy_WP, height, along_normal=along_normal)
    pitch, roll = pitch_roll_from_normal(normal_in_yaw_frame(fit.normal, yaw), exact=exact)
    if heuristics is not None:
        if v_desired_Y is None:
            raise ValueError("v_desired_Y: required with heuristics")
        dpitch, droll = heuristics.offsets(v_desired_Y)
        pitch, roll = pitch + dpitch, roll + droll
    return WalkingPlaneReference(z, pitch, roll, fit.valid, fit.normal, fit.offset)
