"""The blind stair model's inference (F8): a flight of risers learnt from the feet alone.

The model is one-dimensional along the direction d the robot faced when it started: a
point's station is s = d . p_xy [m]. The flight is a sequence of levels (level 0 the
ground the robot started on) separated by risers. Each riser k is known by an interval
[lower_k, upper_k] of stations that contains it, narrowed by what the feet show:

- a foot that stands, settled, on level j at station s puts riser j behind it and riser
  j + 1 ahead of it (by the foot's radius where the foot is on the riser's low side: the
  ball cannot be inside the step);
- a foot that touches something below a level's height, at station s, is on that riser's
  low side (a swing foot stubbed against a riser's face bounds it from behind);
- a settled foot that matches no level, past the last riser, starts a new level: a rise
  (or a drop) found, with its height from that foot.

A regular flight is extrapolated from the risers found: the next two risers at the mean
tread (a prior tread until two are known) and the mean rise, each with a half width (its
uncertainty). A stance foot on the top level beyond the predicted riser by more than that
means the flight has ended. Stations and heights are in the estimator's world frame, so
the model drifts with it; the newest observation wins where it contradicts an older bound
(the model re-anchors at every settled foot), and every interval widens at drift_rate.

The state is one vector (layout below); `observe` advances it by one tick and `risers`
reads the flight out of it.
"""

import dataclasses

import numpy as np

MAX_RISERS = 12
"""The most risers the model holds (a longer flight keeps its first 12)."""

BIN_HEIGHT = 0.02
"""[m] The height bins of the low-side record (see BELOW)."""

NUM_BINS = 15
"""The low-side record's bins: soles up to NUM_BINS x BIN_HEIGHT above the top level."""

# The state vector's layout.
DIRECTION = slice(0, 2)  # d, the unit horizontal direction of the stations
GROUND = 2  # [m] level 0's height
COUNT = 3  # risers found
TOP_STANCE = 4  # [m] the farthest station a settled foot stood at on the top level
_R = 5
LOWER = slice(_R, _R + MAX_RISERS)  # [m] each riser's interval: lower bound
UPPER = slice(_R + MAX_RISERS, _R + 2 * MAX_RISERS)  # [m] upper bound
HEIGHT = slice(_R + 2 * MAX_RISERS, _R + 3 * MAX_RISERS)  # [m] the level after each riser
_B = _R + 3 * MAX_RISERS
BELOW = slice(_B, _B + NUM_BINS)
"""[m] Per bin j: the farthest station (plus the foot's radius) of a sole lower than
(j + 1) x BIN_HEIGHT above the top level, since the top level was found."""
ANCHORS = slice(_B + NUM_BINS, _B + NUM_BINS + 12)  # each foot's settling anchor (4 x 3)
SETTLED_TICKS = slice(_B + NUM_BINS + 12, _B + NUM_BINS + 16)  # ticks within the anchor
_N = _B + NUM_BINS + 16
NARROWEST = slice(_N, _N + MAX_RISERS)
"""[m] Each riser's narrowest interval so far: its middle (the riser's measurement, in the
frame of the feet that bounded it then; successive ones give the tread) ..."""
NARROWEST_WIDTH = slice(_N + MAX_RISERS, _N + 2 * MAX_RISERS)  # [m] ... and its width
STATE_SIZE = _N + 2 * MAX_RISERS


@dataclasses.dataclass(frozen=True)
class InferenceConstants:
    """The inference's constants (not configuration).

    match_tolerance [m]: a sole within this of a level's height stands on it.
    settle_distance [m], settle_ticks: a standing foot is settled once it has stayed
    within settle_distance of where it was for settle_ticks ticks (a foot sliding down a
    riser's face is not). below_margin [m]: a sole this far below a new level's height
    was on its low side. height_gain: the weight of a new settled foot in its level's
    height. min_half_width, max_half_width [m]: the bounds of a riser's uncertainty;
    min_predicted_half_width [m]: a predicted riser's least (the predictions' median error
    on the climbs was 1-5 cm).
    free_sole_margin [m]: a foot in the air this far below a riser's top is behind it (the
    estimate's heights drift by a few cm, so more than a touching foot's match_tolerance).
    min_rise [m]: a settled foot at least this far above or below the top level, past the
    last riser, has found a new level. min_measured_width [m]: a narrower interval was
    closed by contradicting evidence, not measured. drift_rate [m/s]: how fast every riser's interval
    widens (the estimate drifts, mostly in jumps when a foot slips, so old bounds must
    yield to new feet).
    """

    match_tolerance: float = 0.05
    free_sole_margin: float = 0.10
    min_rise: float = 0.06
    min_measured_width: float = 0.005
    drift_rate: float = 0.05
    settle_distance: float = 0.01
    settle_ticks: int = 10
    below_margin: float = 0.03
    height_gain: float = 0.1
    min_half_width: float = 0.015
    min_predicted_half_width: float = 0.03
    max_half_width: float = 0.05


CONSTANTS = InferenceConstants()


def initial_state(yaw: float, feet, foot_radius: float) -> np.ndarray:
    """The model before any riser: stations along the heading `yaw` [rad], level 0 at the
    mean sole height of the feet (4 x 3, world) [m]."""
    feet = np.asarray(feet, dtype=float).reshape(4, 3)
    state = np.zeros(STATE_SIZE)
    d = np.array([np.cos(yaw), np.sin(yaw)])
    state[DIRECTION] = d
    state[GROUND] = np.mean(feet[:, 2]) - foot_radius
    state[TOP_STANCE] = np.max(feet[:, :2] @ d)
    state[LOWER] = -np.inf
    state[UPPER] = np.inf
    state[HEIGHT] = np.nan
    state[BELOW] = -np.inf
    state[ANCHORS] = feet.reshape(12)
    state[NARROWEST] = np.nan
    state[NARROWEST_WIDTH] = np.inf
    return state


def levels(state) -> np.ndarray:
    """The heights [m] of the levels found: level 0, then after each riser found."""
    count = int(state[COUNT])
    return np.concatenate([[state[GROUND]], state[HEIGHT][:count]])


def observe(
    state,
    feet,
    standing,
    touching,
    foot_radius: float,
    dt: float,
    constants: InferenceConstants = CONSTANTS,
) -> np.ndarray:
    """The state after one tick of dt [s]: the feet (4 x 3, the estimate's world positions
    [m]), which of them stand (4 bool: sensed contact in a planned stance) and which touch
    something (4 bool: sensed contact)."""
    state = np.array(state, dtype=float)
    feet = np.asarray(feet, dtype=float).reshape(4, 3)
    standing = np.asarray(standing, dtype=bool)
    touching = np.asarray(touching, dtype=bool)
    d = state[DIRECTION]
    stations = feet[:, :2] @ d
    soles = feet[:, 2] - foot_radius
    settled = _settle(state, feet, standing, constants)
    # Old evidence counts less as the estimate drifts: every interval widens.
    count = int(state[COUNT])
    state[LOWER.start : LOWER.start + count] -= constants.drift_rate * dt
    state[UPPER.start : UPPER.start + count] += constants.drift_rate * dt

    # Every sole low near the top level (a swing's lift, a stub against a face) is behind
    # a riser the feet have yet to find, of a rise above that sole.
    top = levels(state)[-1]
    heights_above = (np.arange(NUM_BINS) + 1) * BIN_HEIGHT
    low = (soles[:, None] - top) < heights_above[None, :]
    reach = np.where(low, stations[:, None] + foot_radius, -np.inf).max(axis=0)
    state[BELOW] = np.maximum(state[BELOW], reach)
    # A foot touching something low (a lower tread, or a riser's face: a stub), or in the
    # air well below a riser's top, is behind it.
    _bound_by_low_soles(
        state,
        stations,
        soles,
        np.where(touching, constants.match_tolerance, constants.free_sole_margin),
        foot_radius,
    )

    for foot in np.flatnonzero(settled):
        _observe_standing(state, stations[foot], soles[foot], foot_radius, constants)
    count = int(state[COUNT])
    width = state[UPPER][:count] - state[LOWER][:count]
    # (An interval closed by contradicting evidence is no measurement.)
    narrower = (width < state[NARROWEST_WIDTH][:count]) & (width > constants.min_measured_width)
    middle = 0.5 * (state[UPPER][:count] + state[LOWER][:count])
    state[NARROWEST.start : NARROWEST.start + count] = np.where(
        narrower, middle, state[NARROWEST][:count]
    )
    state[NARROWEST_WIDTH.start : NARROWEST_WIDTH.start + count] = np.where(
        narrower, width, state[NARROWEST_WIDTH][:count]
    )
    return state


def _settle(state, feet, standing, constants) -> np.ndarray:
    """Updates each foot's settling anchor; the feet settled now (4 bool)."""
    anchors = state[ANCHORS].reshape(4, 3)
    ticks = state[SETTLED_TICKS]
    still = standing & (np.linalg.norm(feet - anchors, axis=1) < constants.settle_distance)
    ticks = np.where(still, ticks + 1, 0.0)
    anchors = np.where(still[:, None], anchors, feet)
    state[ANCHORS] = anchors.reshape(12)
    state[SETTLED_TICKS] = ticks
    return ticks >= constants.settle_ticks


def _bound_by_low_soles(state, stations, soles, margins, foot_radius):
    """A sole below a rising riser's upper level by more than its margin [m] (per foot) is
    on its low side: the riser is ahead of it by the foot's radius at least."""
    count = int(state[COUNT])
    heights = levels(state)
    for k in range(1, count + 1):
        before, after = heights[k - 1], heights[k]
        if after <= before:
            continue
        low = soles < after - margins
        # Only soles that were not already past the riser on its top (a sole low on a
        # later, lower level of the flight would say nothing about this riser).
        low &= stations < state[UPPER][k - 1]
        if low.any():
            _raise_lower(state, k, np.max(stations[low]) + foot_radius)


def _observe_standing(state, station, sole, foot_radius, constants):
    """One settled foot: the bounds it puts on the risers around its level, or a new
    level."""
    heights = levels(state)
    count = len(heights) - 1
    j = int(np.argmin(np.abs(heights - sole)))
    if abs(heights[j] - sole) <= constants.match_tolerance:
        if j >= 1:
            state[HEIGHT.start + j - 1] += constants.height_gain * (sole - heights[j])
            # Riser j is behind the foot: up to the foot's radius ahead of its centre where
            # j rises (the ball can rest on the nose's corner), the radius behind it where
            # j drops (the ball stands on the lower tread, clear of the face above it).
            behind = station + (foot_radius if heights[j] > heights[j - 1] else -foot_radius)
            _lower_upper(state, j, behind)
        if j < count:
            ahead = station + (foot_radius if heights[j + 1] > heights[j] else 0.0)
            _raise_lower(state, j + 1, ahead)
        if j == count:
            state[TOP_STANCE] = max(state[TOP_STANCE], station)
        return
    top = heights[-1]
    past_last = count == 0 or station > state[LOWER][count - 1]
    if not past_last or count >= MAX_RISERS or abs(sole - top) < constants.min_rise:
        return  # a foot between known levels (on a nose, in a gap): no evidence
    rising = sole > top
    lower = state[TOP_STANCE] + (foot_radius if rising else 0.0)
    if rising:
        # The low-side record: the farthest sole clearly below the new level.
        rise = sole - top - constants.below_margin
        bins = int(np.floor(rise / BIN_HEIGHT + 1e-9))
        if bins >= 1:
            lower = max(lower, state[BELOW][min(bins, NUM_BINS) - 1])
    upper = station + (foot_radius if rising else -foot_radius)
    k = count + 1
    state[COUNT] = k
    state[HEIGHT.start + k - 1] = sole
    state[LOWER.start + k - 1] = min(lower, upper)
    state[UPPER.start + k - 1] = upper
    state[TOP_STANCE] = station
    state[BELOW] = -np.inf


def _raise_lower(state, k, value):
    """Riser k's lower bound up to value; where it passes the upper bound, the newer
    evidence wins and the interval closes on it."""
    i = LOWER.start + k - 1
    if value <= state[i]:
        return
    state[i] = value
    u = UPPER.start + k - 1
    if state[u] < value:
        state[u] = value


def _lower_upper(state, k, value):
    """Riser k's upper bound down to value (the newer evidence wins, as above)."""
    u = UPPER.start + k - 1
    if value >= state[u]:
        return
    state[u] = value
    i = LOWER.start + k - 1
    if state[i] > value:
        state[i] = value


def _tread(state, count, prior_tread, prior_tread_sigma, constants):
    """(tread, its uncertainty) [m]: the steps between successive risers' narrowest
    intervals fused with the prior (the prior alone until two are measured)."""
    measured = state[NARROWEST][:count]
    widths = state[NARROWEST_WIDTH][:count]
    valid = np.isfinite(measured) & np.isfinite(widths)
    measured, widths = measured[valid], widths[valid]
    if len(measured) < 2:
        return prior_tread, prior_tread_sigma
    # Each step between successive measurements, as a spread of its two intervals, fused
    # with the prior by precision.
    treads = np.diff(measured)
    variances = (widths[1:] ** 2 + widths[:-1] ** 2) / 12.0
    precision = 1.0 / prior_tread_sigma**2 + np.sum(1.0 / variances)
    tread = (prior_tread / prior_tread_sigma**2 + np.sum(treads / variances)) / precision
    sigma = max(np.sqrt(1.0 / precision), float(np.std(treads)) if len(treads) > 1 else 0.0)
    return float(tread), max(float(sigma), constants.min_half_width)


@dataclasses.dataclass(frozen=True)
class Flight:
    """The flight read out of the model: risers at `stations` [m] (found, then predicted),
    each with a half width [m] and the level height after it [m]; `found` of them found;
    `frontier` [m]: the station up to which the model knows (beyond it, it guesses the
    last level continues); `ground` [m]: level 0; `rise`, `tread` [m]: the regular
    flight's (NaN before a riser is found)."""

    stations: np.ndarray
    half_widths: np.ndarray
    heights: np.ndarray
    found: int
    frontier: float
    ground: float
    rise: float
    tread: float

    def height_at(self, station) -> np.ndarray:
        """The model's height [m] at stations (any shape): each level flat, and a ramp
        across each riser's uncertainty."""
        station = np.asarray(station, dtype=float)
        height = np.full(station.shape, self.ground)
        before = self.ground
        for s, w, h in zip(self.stations, self.half_widths, self.heights):
            ramp = np.clip((station - (s - w)) / (2.0 * w), 0.0, 1.0)
            height = height + ramp * (h - before)
            before = h
        return height


def risers(
    state,
    *,
    prior_tread: float,
    prior_tread_sigma: float,
    foot_radius: float,
    predicted: int = 2,
    constants: InferenceConstants = CONSTANTS,
) -> Flight:
    """The flight: the risers found, then, unless it ended, `predicted` more at the tread
    and the mean rise. The tread is the steps between successive risers' narrowest
    intervals fused with prior_tread [m] (uncertainty prior_tread_sigma [m]). The first
    riser sits at its interval's middle; each later one at its interval's middle and where
    the tread puts it, weighted by their precisions; half the interval (at most the
    tread's uncertainty) is its half width. A foot on the top level past the first
    predicted riser by its half width means the flight has ended."""
    count = int(state[COUNT])
    heights = levels(state)
    frontier = state[TOP_STANCE] + foot_radius
    if count == 0:
        return Flight(
            np.zeros(0), np.zeros(0), np.zeros(0), 0, frontier, state[GROUND], np.nan, np.nan
        )
    tread, sigma = _tread(state, count, prior_tread, prior_tread_sigma, constants)
    lower, upper = state[LOWER][:count], state[UPPER][:count]
    stations = np.empty(count)
    half = np.empty(count)
    for k in range(count):
        middle = 0.5 * (lower[k] + upper[k])
        if k == 0:
            stations[k], half[k] = middle, 0.5 * (upper[k] - lower[k])
            continue
        # The interval (as a spread of (u - l) / sqrt(12)) fused with the regular flight's
        # prediction, each weighted by its precision.
        spread = max(upper[k] - lower[k], 1e-6) / np.sqrt(12.0)
        weight = sigma**2 / (sigma**2 + spread**2)
        fused = weight * middle + (1.0 - weight) * (stations[k - 1] + tread)
        stations[k] = np.clip(fused, lower[k], upper[k])
        half[k] = min(0.5 * (upper[k] - lower[k]), sigma)
    half = np.clip(half, constants.min_half_width, constants.max_half_width)
    sigma = max(sigma, constants.min_half_width)
    rise = float(np.mean(np.diff(heights)))
    # The next riser is ahead of every foot that stood on the top level.
    next_station = max(stations[-1] + tread, state[TOP_STANCE] + foot_radius)
    ahead = np.zeros(0)
    if state[TOP_STANCE] <= stations[-1] + tread + sigma:
        ahead = next_station + tread * np.arange(predicted)
        frontier = ahead[-1] + 0.5 * tread
    return Flight(
        np.concatenate([stations, ahead]),
        np.concatenate(
            [
                half,
                np.clip(
                    (np.arange(len(ahead)) + 1) * sigma,
                    constants.min_predicted_half_width,
                    constants.max_half_width,
                ),
            ]
        ),
        np.concatenate([heights[1:], heights[-1] + rise * (np.arange(len(ahead)) + 1)]),
        count,
        float(frontier),
        float(state[GROUND]),
        rise,
        float(tread),
    )
