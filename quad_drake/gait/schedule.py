"""The gait scheduler's schedule as pure functions of its state vector (paper section 3.5).

GaitScheduler (gait_scheduler.py) is the Drake plumbing: it keeps one state vector (the
layout below), evaluates its inputs and hands them to these functions (and to horizon.py's
contact table), which return new vectors and arrays and never modify their arguments. The
rules they implement:

The gait phase p advances by period / T each tick; leg i is in stance while
(p - sigma_i) mod 1 < phi_i (gaits.leg_schedule). The robot stands (all legs in stance)
until start_time, then runs the commanded gait.

Switching gaits (stand -> gait at start_time, or a new gait_command) never interrupts or
restarts a swing:

1. The switch waits for a tick at which every leg that was in swing at the previous tick
   touches down (at start_time from the stand that is the first tick; in a trot every half
   cycle, in the walk every quarter cycle).
2. The new gait starts at a phase c: one of its segment boundaries (touchdown or lift-off
   phases), where the legs it has in swing are exactly at lift-off (swing_progress 0), or
   the old phase itself. A leg that the new gait has in swing at c, but that is mid-swing
   there or was in swing at the previous tick (it only just touched down), is *held* in
   stance until its next scheduled lift-off, which it then makes from swing_progress 0.
   c is the candidate with the fewest held legs, then the one nearest the old phase (so a
   gait with the same pattern, e.g. a trot with another cycle duration, keeps its phase).

Hence swing_progress only ever rises by period / swing_duration per tick from 0 at lift-off
to ~1 at touchdown. stance_progress may jump at a switch (the new gait's stance of a leg
ends at a different time); a held leg's stance_progress runs over the whole hold.

The per-leg stance offsets and fractions in the state are the active gait's, except for a
leg that touched down early (paper eq. 9), with early contact on: a leg planned in swing
whose detected contact is 1 at a tick at which its swing_progress >=
params.early_contact_min_progress (so a foot still on the ground just after lift-off is not
taken for a touchdown) enters stance at that tick. Its offset and fraction in the state
become (gaits.early_contact_segment)

    delta_p = (sigma - p) mod 1    (scheduled touchdown - now, fraction of the cycle)
    sigma' = sigma - delta_p,  phi' = phi + delta_p,

so its stance starts now and still ends at its scheduled lift-off sigma + phi; at that
lift-off the gait's values are restored (a gait switch also replaces them). Everything else
follows from the state: contact 1 and swing_progress 0 from that tick, stance_progress over
the lengthened segment, and the contact table predicts the leg in stance until the scheduled
lift-off; the table cannot foresee later early touchdowns. Given the swing reference
heights (controller.schedule.touchdown_only_descending, ours), a contact counts only while
the leg's swing reference is not rising; given a touchdown gate
(controller.schedule.touchdown_on_mapped_ground, ours; the footstep planner's check against
the terrain map), only where the gate is 1.

The opposite case (paper 3.5: planned in stance, no contact) with late contact on: a leg
planned in stance whose detected contact is 0 at a tick at which its stance_progress >=
params.late_contact_min_progress (earlier the foot may still be landing) is *reaching*: it
reports contact 0 and swing_progress exactly 1 (its swing is over; the leg controllers move
the foot straight down rather than push on air, and the MPC's table row 0 plans it no
force) until its sensor reports contact or its scheduled lift-off comes. A foot that slips
off a step's nose, or steps down into a lower tread, so finds the ground again instead of
pushing the body over. The later table rows assume it finds the ground at once.

With late contact on and params.liftoff_max_wait > 0 (ours), a leg does not lift off on
schedule while a leg the gait has in stance after that lift-off senses no contact: it
stays in stance through each such tick, for at most liftoff_max_wait, and then swings in
the time left before its scheduled touchdown (its stance fraction is lengthened up to
the tick it lifts off and restored at that touchdown; an eq. 9 offset is dropped). Why:
going down stairs blind, the old diagonal lifted off on schedule while the new one was
still reaching for the lower tread, and for a moment no foot carried the robot. The
contact table assumes each postponed lift-off comes at the next tick.

With both off, or no detected contact, the schedule is purely time-based.
"""

import dataclasses
import math

import numpy as np

from quad_drake.gait.gaits import (
    NUM_LEGS,
    PHASE_TOLERANCE,
    Gait,
    early_contact_segment,
    leg_schedule,
)

# Layout of the state vector (GaitScheduler's discrete state).
TIME = 0  # time of the tick this state describes [s]
PHASE = 1  # gait phase p in [0, 1)
ACTIVE = 2  # index of the active gait in `gaits`; -1 = the stand before start_time
PENDING = 3  # index of the commanded gait (== ACTIVE when no switch is pending)
CYCLE = 4  # cycle duration of the active gait [s]
OFFSETS = slice(5, 9)  # per-leg stance offsets (eq. 9 modifies them per leg)
FRACTIONS = slice(9, 13)  # per-leg stance fractions (idem)
HELD = slice(13, 17)  # 1: leg held in stance until its next scheduled lift-off
HOLD_START = slice(17, 21)  # phase at which the hold started
HOLD_LENGTH = slice(21, 25)  # length of the hold, fraction of the cycle, in (0, 1]
EARLY = slice(25, 29)  # 1: leg touched down early, offset/fraction modified (eq. 9)
REACHING = slice(29, 33)  # 1: planned in stance, no contact sensed: reaching down
REFERENCE_Z = slice(33, 37)  # each foot's swing reference height at the last tick [m]
WAITED = slice(37, 41)  # 1: lift-off postponed for support, fraction lengthened
STATE_SIZE = 41

STAND_INDEX = -1


@dataclasses.dataclass(frozen=True, eq=False)
class ScheduleSpec:
    """Everything the schedule (and horizon.py's contact table) needs besides the state
    (make_spec builds it).

    gaits: the gaits gait_command indexes (gaits.Gait).
    params: the scheduler's GaitSchedulerParams (period, start_time, the early/late contact
      thresholds, liftoff_max_wait).
    early_contact, late_contact: the rules of the module docstring are on.
    boundaries: per gait, the phases of its segment boundaries (gait_boundaries).
    table_ticks: the ticks (after the state's tick) at which the contact table's rows are
      planned."""

    gaits: tuple
    params: object
    early_contact: bool
    late_contact: bool
    boundaries: tuple
    table_ticks: tuple


def make_spec(gaits, params, *, early_contact: bool, late_contact: bool) -> ScheduleSpec:
    gaits = tuple(gaits)
    return ScheduleSpec(
        gaits=gaits,
        params=params,
        early_contact=bool(early_contact),
        late_contact=bool(late_contact),
        boundaries=tuple(gait_boundaries(gait) for gait in gaits),
        table_ticks=tuple(
            int(math.floor(k * params.mpc_dt / params.period + 1e-6))
            for k in range(params.horizon_steps)
        ),
    )


def initial_state(spec: ScheduleSpec, default_index: int) -> np.ndarray:
    """The state before the first tick: the stand, gait `default_index` pending."""
    initial = np.zeros(STATE_SIZE)
    initial[ACTIVE] = STAND_INDEX
    initial[PENDING] = default_index
    initial[CYCLE] = spec.gaits[default_index].cycle_duration
    initial[FRACTIONS] = 1.0
    initial[HOLD_LENGTH] = 1.0
    return initial


def gait_boundaries(gait: Gait) -> np.ndarray:
    """The phases of `gait`'s segment boundaries (touchdowns and lift-offs), and 0."""
    offsets = np.asarray(gait.stance_offsets, dtype=float)
    fractions = np.asarray(gait.stance_fractions, dtype=float)
    liftoffs = np.mod(offsets + fractions, 1.0)[fractions < 1.0 - PHASE_TOLERANCE]
    return np.unique(np.round(np.mod(np.concatenate([[0.0], offsets, liftoffs]), 1.0), 12))


def gait_segments(spec: ScheduleSpec, index: int):
    """(stance_offsets, stance_fractions) of gait `index` (the stand for -1)."""
    if index == STAND_INDEX:
        return np.zeros(NUM_LEGS), np.ones(NUM_LEGS)
    gait = spec.gaits[index]
    return (
        np.asarray(gait.stance_offsets, dtype=float),
        np.asarray(gait.stance_fractions, dtype=float),
    )


def gait_fractions(spec: ScheduleSpec, x) -> np.ndarray:
    """The active gait's stance fractions (not eq. 9's), 1 in the stand."""
    return gait_segments(spec, int(x[ACTIVE]))[1]


def swing_durations(spec: ScheduleSpec, x) -> np.ndarray:
    """The active gait's (1 - phi_i) T (not eq. 9's phi')."""
    return (1.0 - gait_fractions(spec, x)) * x[CYCLE]


def stance_durations(spec: ScheduleSpec, x) -> np.ndarray:
    """The active gait's phi_i T (not eq. 9's phi')."""
    return gait_fractions(spec, x) * x[CYCLE]


def phase_rate(x) -> float:
    """Phase advance per second (the stand before start_time does not advance)."""
    return 0.0 if int(x[ACTIVE]) == STAND_INDEX else 1.0 / x[CYCLE]


def switch_allowed(params, time: float) -> bool:
    return time >= params.start_time - 0.5 * params.period


def legs(x, reaching: bool = True):
    """(contact, swing_progress, stance_progress) of state x, per leg; with `reaching`
    False the planned ones (a leg reaching for a late contact counted in stance)."""
    contact, swing_progress, stance_progress = leg_schedule(x[PHASE], x[OFFSETS], x[FRACTIONS])
    held = x[HELD] > 0.5
    hold_progress = np.minimum(
        np.maximum(np.mod(x[PHASE] - x[HOLD_START], 1.0) / x[HOLD_LENGTH], 0.0), 1.0
    )
    contact = contact | held
    swing_progress = np.where(held, 0.0, swing_progress)
    stance_progress = np.where(held, hold_progress, stance_progress)
    if reaching:
        lost = x[REACHING] > 0.5
        contact = contact & ~lost
        swing_progress = np.where(lost, 1.0, swing_progress)
        stance_progress = np.where(lost, 0.0, stance_progress)
    return contact, swing_progress, stance_progress


# The tick.


def update(
    spec: ScheduleSpec,
    x,
    time: float,
    pending: int,
    *,
    detected=None,
    reference_z=None,
    touchdown_gate=None,
) -> np.ndarray:
    """The state at tick `time` from the state x of the previous tick, with gait `pending`
    commanded. detected (bool, 4): the foot sensors' contact, or None (time-based only);
    read only with early or late contact on. reference_z (4): each foot's swing reference
    height, or None; touchdown_gate (bool, 4), or None: with early contact on, a contact
    is a touchdown only while the reference is not rising and where the gate is True."""
    x_next = advance(spec, x, time, pending)
    if detected is not None and spec.late_contact and spec.params.liftoff_max_wait > 0:
        postponed = wait_for_support(spec, x, x_next, detected)
        if postponed is not None:
            x_next = advance(spec, postponed, time, pending)
    if detected is not None:
        if spec.early_contact:
            touching = detected
            if reference_z is not None:
                # A contact while the swing reference still rises is the foot meeting an
                # obstacle (a riser) on its way up, not a touchdown.
                touching = detected & (reference_z <= x[REFERENCE_Z] + 1e-6)
                x_next[REFERENCE_Z] = reference_z
            if touchdown_gate is not None:
                # Where the map says the foot is not on the ground (a step's nose, a
                # riser's face), its contact is no touchdown.
                touching = touching & touchdown_gate
            x_next = touch_down_early(spec, x_next, touching)
        if spec.late_contact:
            x_next = reach_for_late_contact(spec, x_next, detected)
    return x_next


def advance(spec: ScheduleSpec, x, time: float, pending: int) -> np.ndarray:
    """The state at tick `time` from the state x of the previous tick (the time-based
    schedule: phase, holds, restored segments and gait switches)."""
    x = np.array(x, dtype=float)
    active = int(x[ACTIVE])
    old_phase = x[PHASE]
    phase = float(np.mod(old_phase + (time - x[TIME]) * phase_rate(x), 1.0))
    held = x[HELD] > 0.5
    nominal_old = leg_schedule(old_phase, x[OFFSETS], x[FRACTIONS])[0]
    nominal_new = leg_schedule(phase, x[OFFSETS], x[FRACTIONS])[0]
    contact_old = nominal_old | held
    liftoff = nominal_old & ~nominal_new
    held = held & ~liftoff  # released at the scheduled lift-off
    contact_new = nominal_new | held
    # An early-contact stance ends at the gait's lift-off: the gait's values return.
    restore = (x[EARLY] > 0.5) & liftoff
    if np.any(restore):
        offsets, fractions = gait_segments(spec, active)
        x[OFFSETS] = np.where(restore, offsets, x[OFFSETS])
        x[FRACTIONS] = np.where(restore, fractions, x[FRACTIONS])
        x[EARLY] = np.where(restore, 0.0, x[EARLY])
    x[REACHING] = np.where(liftoff, 0.0, x[REACHING])
    # A postponed lift-off's swing ends at the gait's touchdown: the gait's fraction
    # returns there.
    touchdown = ~nominal_old & nominal_new & (x[WAITED] > 0.5)
    if np.any(touchdown):
        fractions = gait_segments(spec, active)[1]
        x[FRACTIONS] = np.where(touchdown, fractions, x[FRACTIONS])
        x[WAITED] = np.where(touchdown, 0.0, x[WAITED])
    x[TIME] = time
    x[PHASE] = phase
    x[HELD] = held
    x[PENDING] = pending
    if (
        pending != active
        and switch_allowed(spec.params, time)
        and np.all(contact_old | contact_new)
    ):
        _start_gait(spec, x, pending, contact_old, phase)
    return x


def _start_gait(spec: ScheduleSpec, x, index: int, contact_before, old_phase: float):
    """Switches x, in place, to gait `index` (module docstring, step 2). The candidate start
    phases are its boundaries and the old phase itself (which keeps the phase of a gait with
    the same pattern exactly, e.g. in a double-support window)."""
    gait = spec.gaits[index]
    offsets = np.asarray(gait.stance_offsets, dtype=float)
    fractions = np.asarray(gait.stance_fractions, dtype=float)
    phases = np.append(spec.boundaries[index], old_phase)
    contact, swing_progress, _ = leg_schedule(phases, offsets, fractions)
    # Held: in swing at the start, but mid-swing or in swing at the tick before.
    held = ~contact & ((swing_progress > 1e-6) | ~contact_before[None, :])
    # Rounded so that a tie (two phases equally near) is broken the same way however
    # the phase was accumulated: by the lower boundary.
    distance = np.round(np.abs(np.mod(phases - old_phase + 0.5, 1.0) - 0.5), 6)
    best = int(np.argmin(held.sum(axis=1) + distance))
    start = phases[best]
    hold_length = np.mod(offsets + fractions - start, 1.0)
    hold_length[hold_length < PHASE_TOLERANCE] = 1.0
    x[ACTIVE] = index
    x[PHASE] = start
    x[CYCLE] = gait.cycle_duration
    x[OFFSETS] = offsets
    x[FRACTIONS] = fractions
    x[HELD] = held[best]
    x[HOLD_START] = start
    x[HOLD_LENGTH] = hold_length
    x[EARLY] = 0.0  # the new gait's values replace eq. 9's
    x[REACHING] = 0.0
    x[WAITED] = 0.0


def touch_down_early(spec: ScheduleSpec, x, detected) -> np.ndarray:
    """Tick-state x with eq. 9 applied to the legs that are in swing, with swing_progress
    >= early_contact_min_progress, and whose `detected` is True."""
    x = np.array(x, dtype=float)
    contact, swing_progress, _ = legs(x, reaching=False)
    early = detected & ~contact & (swing_progress >= spec.params.early_contact_min_progress)
    if np.any(early):
        # A swing after a postponed lift-off: eq. 9 from the gait's fraction.
        waited = x[WAITED] > 0.5
        base = np.where(waited, gait_segments(spec, int(x[ACTIVE]))[1], x[FRACTIONS])
        offsets, fractions, _ = early_contact_segment(x[PHASE], x[OFFSETS], base)
        x[WAITED] = np.where(early, 0.0, x[WAITED])
        x[OFFSETS] = np.where(early, offsets, x[OFFSETS])
        x[FRACTIONS] = np.where(early, fractions, x[FRACTIONS])
        x[EARLY] = np.where(early, 1.0, x[EARLY])
    return x


def wait_for_support(spec: ScheduleSpec, x, after, detected):
    """None, or a copy of the previous tick's state x in which the legs that lift off
    in `after` (x advanced to this tick) stay in stance through this tick: when a leg
    the gait has in stance after the lift-off senses no contact (it is still reaching
    for a lower tread), lifting off would leave the robot short of support. A postponed
    leg's stance segment starts at the gait's touchdown (an eq. 9 offset is dropped)
    and lasts to this tick; its fraction is lengthened by at most liftoff_max_wait; its
    swing still ends at the gait's touchdown."""
    active = int(x[ACTIVE])
    if active == STAND_INDEX or int(after[ACTIVE]) != active:
        return None  # the stand, or a gait switch: its own rules hold the legs
    before = legs(x, reaching=False)[0]
    planned = legs(after, reaching=False)[0]
    lifting = before & ~planned
    if not np.any(lifting) or not np.any(planned & ~detected):
        return None
    offsets, fractions = gait_segments(spec, active)
    rate = phase_rate(x)
    since_touchdown = np.mod(after[PHASE] - offsets, 1.0)
    lengthened = since_touchdown + 0.5 * spec.params.period * rate
    postpone = lifting & (lengthened < fractions + spec.params.liftoff_max_wait * rate)
    if not np.any(postpone):
        return None
    x = np.array(x, dtype=float)
    x[OFFSETS] = np.where(postpone, offsets, x[OFFSETS])
    x[FRACTIONS] = np.where(postpone, lengthened, x[FRACTIONS])
    x[EARLY] = np.where(postpone, 0.0, x[EARLY])
    x[WAITED] = np.where(postpone, 1.0, x[WAITED])
    return x


def reach_for_late_contact(spec: ScheduleSpec, x, detected) -> np.ndarray:
    """Paper 3.5, the opposite case: tick-state x in which a leg planned in stance
    (stance_progress >= late_contact_min_progress) whose foot senses no contact reaches
    down (reported as a swing at progress 1, no force planned) until it senses one."""
    x = np.array(x, dtype=float)
    planned, _, stance_progress = legs(x, reaching=False)
    lost = planned & ~detected & (stance_progress >= spec.params.late_contact_min_progress)
    x[REACHING] = np.where(planned & ((x[REACHING] > 0.5) | lost) & ~detected, 1.0, 0.0)
    return x
