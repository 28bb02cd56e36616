"""Time-based gait scheduler, paper section 3.5 (after Carlo et al. 2018).

A gait (gaits.py) is a cycle duration T and, per leg i, a stance offset sigma_i and a stance
fraction phi_i of the cycle. The scheduler's gait phase p advances by period / T each tick;
leg i is in stance (s_i = 1) while (p - sigma_i) mod 1 < phi_i and in swing (s_i = 0) for
the rest of its cycle. The robot stands (all legs in stance) until `start_time`, then runs
the commanded gait. Legs are ordered FR, FL, RR, RL in every port.

Switching gaits (stand -> gait at start_time, or a new `gait_command`) never interrupts or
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
leg that touched down early (paper eq. 9), when the scheduler is built with
early_contact=True: a leg planned in swing whose `detected_contact` input is 1 at a tick at
which its swing_progress >= params.early_contact_min_progress (so a foot still on the ground
just after lift-off is not taken for a touchdown) enters stance at that tick. Its offset and
fraction in the state become (gaits.early_contact_segment)

    delta_p = (sigma - p) mod 1    (scheduled touchdown - now, fraction of the cycle)
    sigma' = sigma - delta_p,  phi' = phi + delta_p,

so its stance starts now and still ends at its scheduled lift-off sigma + phi; at that
lift-off the gait's values are restored (a gait switch also replaces them). Everything else
follows from the state: contact 1 and swing_progress 0 from that tick, stance_progress over
the lengthened segment, and the contact table predicts the leg in stance until the scheduled
lift-off; the table cannot foresee later early touchdowns. With the optional
swing_reference input connected (controller.schedule.touchdown_only_descending, ours), a
contact counts only while the leg's swing reference is not rising; with the optional
touchdown_gate input connected (controller.schedule.touchdown_on_mapped_ground, ours; the
footstep planner's check against the terrain map), only where the gate is 1.

The opposite case (paper 3.5: planned in stance, no contact) when built with
late_contact=True: a leg planned in stance whose detected_contact is 0 at a tick at which
its stance_progress >= params.late_contact_min_progress (earlier the foot may still be
landing) is *reaching*: it reports contact 0 and swing_progress exactly 1 (its swing is
over; the leg controllers move the foot straight down rather than push on air, and the
MPC's table row 0 plans it no force) until its sensor reports contact or its scheduled
lift-off comes. A foot that slips off a step's nose, or steps down into a lower tread, so
finds the ground again instead of pushing the body over. The later table rows assume it
finds the ground at once.

With late contact on and params.liftoff_max_wait > 0 (ours), a leg does not lift off on
schedule while a leg the gait has in stance after that lift-off senses no contact: it
stays in stance through each such tick, for at most liftoff_max_wait, and then swings in
the time left before its scheduled touchdown (its stance fraction is lengthened up to
the tick it lifts off and restored at that touchdown; an eq. 9 offset is dropped). Why:
going down stairs blind, the old diagonal lifted off on schedule while the new one was
still reaching for the lower tread, and for a moment no foot carried the robot. The
contact table assumes each postponed lift-off comes at the next tick.

With both off, or detected_contact unconnected, the schedule is purely time-based.
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from quad_drake.common.timing import timed
from quad_drake.gait.gaits import (
    GAIT_NAMES,
    NUM_LEGS,
    PHASE_TOLERANCE,
    Gait,
    early_contact_segment,
    gait_named,
    leg_schedule,
)


@dataclasses.dataclass
class GaitSchedulerParams:
    """gait: library name of the gait run after start_time (gaits.GAIT_NAMES).
    cycle_duration [s]: its cycle duration (> 0; trot: 0.3 = 10 MPC steps of 30 ms).
    start_time [s]: the robot stands (all legs in stance) before it, then runs the gait.
    period [s]: scheduler tick (500 Hz, as the paper's low-level loop).
    mpc_dt [s], horizon_steps: spacing and number of rows of the contact_table output.
    early_contact_min_progress: with early contact on, a detected contact ends a swing early
      only once its swing_progress is at least this (in (0, 1]; before it the foot is taken
      to be still leaving the ground).
    late_contact_min_progress: with early contact on, a leg planned in stance whose sensor
      reports no contact from this stance_progress on reaches down for the ground (paper
      3.5, the opposite case; before it the foot is taken to be still landing).
    liftoff_max_wait [s]: with late contact on, a leg at its scheduled lift-off stays in
      stance, up to this long, while any leg the gait has in stance after that lift-off
      senses no contact (ours; 0 = off)."""

    gait: str = "trot"
    cycle_duration: float = 0.3
    start_time: float = 1.0
    period: float = 0.002
    mpc_dt: float = 0.03
    horizon_steps: int = 10
    early_contact_min_progress: float = 0.5
    late_contact_min_progress: float = 0.2
    liftoff_max_wait: float = 0.0

    def validate(self, gait_names=GAIT_NAMES):
        """gait_names: the names `gait` may take (the library's; a GaitScheduler built with
        its own list of gaits passes their names)."""
        if self.gait not in gait_names:
            raise ValueError(
                f"controller.gait: unknown gait {self.gait!r} "
                f"(choose one of {', '.join(gait_names)})"
            )
        if not 0 < self.period <= 0.02:
            raise ValueError(f"controller.period: must be in (0, 0.02] s, got {self.period}")
        if not self.cycle_duration > 0:
            raise ValueError(
                f"controller.schedule.cycle_duration: must be > 0, got {self.cycle_duration}"
            )
        if self.cycle_duration < 4 * self.period:
            raise ValueError(
                "controller.schedule.cycle_duration: must be at least 4 periods, "
                f"got {self.cycle_duration}"
            )
        if not (math.isfinite(self.start_time) and self.start_time >= 0):
            raise ValueError(f"controller.schedule.start_time: must be >= 0, got {self.start_time}")
        if not self.mpc_dt >= self.period:
            raise ValueError(
                f"controller.mpc.dt: must be >= period ({self.period}), got {self.mpc_dt}"
            )
        if not isinstance(self.horizon_steps, int) or self.horizon_steps < 1:
            raise ValueError(
                f"controller.mpc.horizon_steps: must be an integer >= 1, got {self.horizon_steps!r}"
            )
        if not 0 <= self.late_contact_min_progress < 1:
            raise ValueError(
                "controller.schedule.late_contact_min_progress: must be in "
                f"[0, 1), got {self.late_contact_min_progress}"
            )
        if not (math.isfinite(self.liftoff_max_wait) and self.liftoff_max_wait >= 0):
            raise ValueError(
                f"controller.schedule.liftoff_max_wait: must be >= 0 s, got {self.liftoff_max_wait}"
            )
        if not 0 < self.early_contact_min_progress <= 1:
            raise ValueError(
                "controller.schedule.early_contact_min_progress: must be in "
                f"(0, 1], got {self.early_contact_min_progress}"
            )


# Layout of the discrete state (one vector).
_TIME = 0  # time of the tick this state describes [s]
_PHASE = 1  # gait phase p in [0, 1)
_ACTIVE = 2  # index of the active gait in `gaits`; -1 = the stand before start_time
_PENDING = 3  # index of the commanded gait (== _ACTIVE when no switch is pending)
_CYCLE = 4  # cycle duration of the active gait [s]
_OFFSETS = slice(5, 9)  # per-leg stance offsets (eq. 9 modifies them per leg)
_FRACTIONS = slice(9, 13)  # per-leg stance fractions (idem)
_HELD = slice(13, 17)  # 1: leg held in stance until its next scheduled lift-off
_HOLD_START = slice(17, 21)  # phase at which the hold started
_HOLD_LENGTH = slice(21, 25)  # length of the hold, fraction of the cycle, in (0, 1]
_EARLY = slice(25, 29)  # 1: leg touched down early, offset/fraction modified (eq. 9)
_REACHING = slice(29, 33)  # 1: planned in stance, no contact sensed: reaching down
_REFERENCE_Z = slice(33, 37)  # each foot's swing reference height at the last tick [m]
_WAITED = slice(37, 41)  # 1: lift-off postponed for support, fraction lengthened
_STATE_SIZE = 41

_STAND_INDEX = -1


class GaitScheduler(LeafSystem):
    """Planned contact of each leg from the gait and time (see module docstring; paper 3.5).

    .. pydrake_system::

        name: gait_scheduler
        input_ports:
        - gait_command (optional)
        - detected_contact (optional)
        - swing_reference (optional)
        - touchdown_gate (optional)
        output_ports:
        - contact
        - swing_progress
        - stance_progress
        - swing_duration
        - stance_duration
        - contact_table

    Every vector is per leg FR, FL, RR, RL; all outputs are computed from the discrete state
    only (updated every `period`), i.e. they describe the last tick.

    gait_command (1): index into `gaits` of the gait to run; unconnected, the gait named
      params.gait. Takes effect at the next clean instant (module docstring).
    detected_contact (4): 1 = the foot sensor (contact detector) says contact. Read only
      when built with early_contact=True, and only by the update (no direct feedthrough):
      it ends a swing early (eq. 9, module docstring). Unconnected: time-based only.
    swing_reference (12): p_WF reference of each foot from the swing controller (its state
      output, so the last tick's). Connected, a contact while a leg's reference height
      rises is not a touchdown: the foot has met a riser on its way up (after a stumble
      restart, controller.swing.stub_distance, the reference climbs again late in
      the swing), and a stance on the riser's face would slide down it.
    touchdown_gate (4): connected, a contact counts as a touchdown only where it is 1 (the
      footstep planner's: 0 where the terrain map puts the ground well below the foot).
    contact (4): planned stance 1, swing 0.
    swing_progress (4): 0 at lift-off to ~1 at touchdown through the current swing, 0 in
      stance.
    stance_progress (4): 0 at touchdown to ~1 at lift-off through the current stance, 0 in
      swing; 0.5 (mid-stance) for a leg that never lifts off (stand).
    swing_duration, stance_duration (4) [s]: the active gait's (1 - phi_i) T and phi_i T, so
      they sum to its cycle duration T (also while a leg is held, after an early
      touchdown or a postponed lift-off: they stay the gait's, not eq. 9's phi'). Stand
      (the "stand" gait, or before start_time with T of the gait params.gait names):
      swing 0, stance T.
    contact_table (horizon_steps * 4): step-major (step k, then legs), the contact planned
      at (tick time) + k mpc_dt for k = 0 .. horizon_steps - 1 (the last tick at or before
      it if mpc_dt is not a multiple of period), predicted exactly as the
      scheduler will run, including a pending switch (start_time or a gait_command) and
      assuming the command stays as it is and no further early touchdown. Row 0 equals
      `contact`.
    """

    def __init__(
        self,
        *,
        params: GaitSchedulerParams,
        gaits=None,
        early_contact: bool = False,
        late_contact: bool = False,
    ):
        """gaits: the gaits gait_command indexes (a list of gaits.Gait, each with its own
        cycle duration); default the one library gait params.gait with
        params.cycle_duration. The (first) gait named params.gait runs when gait_command
        is unconnected; the stand before start_time reports its cycle duration.
        early_contact: end a swing at a detected contact (paper eq. 9; scenario key
        controller.early_contact); False (the baseline) ignores detected_contact.
        late_contact: a leg planned in stance that senses no contact reaches down for the
        ground (module docstring; on with controller.early_contact)."""
        super().__init__()
        self._early_contact = bool(early_contact)
        self._late_contact = bool(late_contact)
        if gaits is None:
            params.validate()
            gaits = [gait_named(params.gait, params.cycle_duration)]
        self._gaits = tuple(gaits)
        names = [gait.name for gait in self._gaits]
        params.validate(gait_names=names)
        self.set_name("gait_scheduler")
        self._params = params
        self._default_index = names.index(params.gait)
        for gait in self._gaits:
            gait.validate()
            swings = gait.swing_durations()
            if np.any((swings > 0) & (swings < params.period)):
                raise ValueError(
                    f"controller.gait: gait {gait.name!r} has a swing shorter than one period"
                )
        self._boundaries_of = [self._boundaries(gait) for gait in self._gaits]
        # Ticks (after the state's tick) at which the contact table's rows are planned.
        self._table_ticks = [
            int(math.floor(k * params.mpc_dt / params.period + 1e-6))
            for k in range(params.horizon_steps)
        ]

        initial = np.zeros(_STATE_SIZE)
        initial[_ACTIVE] = _STAND_INDEX
        initial[_PENDING] = self._default_index
        initial[_CYCLE] = self._gaits[self._default_index].cycle_duration
        initial[_FRACTIONS] = 1.0
        initial[_HOLD_LENGTH] = 1.0
        self._state_index = self.DeclareDiscreteState(initial)

        self.gait_command_input = self.DeclareVectorInputPort("gait_command", 1)
        self.detected_contact_input = self.DeclareVectorInputPort("detected_contact", NUM_LEGS)
        self.swing_reference_input = self.DeclareVectorInputPort("swing_reference", 3 * NUM_LEGS)
        self.touchdown_gate_input = self.DeclareVectorInputPort("touchdown_gate", NUM_LEGS)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            params.period, 0.0, timed("gait_scheduler")(self._calc_update)
        )

        state_only = {self.discrete_state_ticket(self._state_index)}
        self.contact_output = self.DeclareVectorOutputPort(
            "contact", NUM_LEGS, self._calc_contact, prerequisites_of_calc=state_only
        )
        self.swing_progress_output = self.DeclareVectorOutputPort(
            "swing_progress", NUM_LEGS, self._calc_swing_progress, prerequisites_of_calc=state_only
        )
        self.stance_progress_output = self.DeclareVectorOutputPort(
            "stance_progress",
            NUM_LEGS,
            self._calc_stance_progress,
            prerequisites_of_calc=state_only,
        )
        self.swing_duration_output = self.DeclareVectorOutputPort(
            "swing_duration", NUM_LEGS, self._calc_swing_duration, prerequisites_of_calc=state_only
        )
        self.stance_duration_output = self.DeclareVectorOutputPort(
            "stance_duration",
            NUM_LEGS,
            self._calc_stance_duration,
            prerequisites_of_calc=state_only,
        )
        self.contact_table_output = self.DeclareVectorOutputPort(
            "contact_table",
            params.horizon_steps * NUM_LEGS,
            self._calc_contact_table,
            prerequisites_of_calc=state_only,
        )

    # Read-only views of the state (for tests, logging and plots).

    @property
    def gaits(self):
        """The gaits gait_command indexes."""
        return self._gaits

    def phase(self, context) -> float:
        """The gait phase in [0, 1) of the active gait (0 while standing before start)."""
        return float(self._state(context)[_PHASE])

    def active_gait_index(self, context) -> int:
        """Index into `gaits` of the running gait; -1 while standing before start_time."""
        return int(self._state(context)[_ACTIVE])

    @property
    def early_contact(self) -> bool:
        """Whether detected_contact ends swings early (eq. 9)."""
        return self._early_contact

    def stance_offsets(self, context) -> np.ndarray:
        """Per leg, the stance offsets in use: the active gait's, or eq. 9's sigma' for a leg
        in an early-contact stance (all 0 in the stand before start_time)."""
        return self._state(context)[_OFFSETS].copy()

    def stance_fractions(self, context) -> np.ndarray:
        """Per leg, the stance fractions in use: the active gait's, or eq. 9's phi'."""
        return self._state(context)[_FRACTIONS].copy()

    def early_contact_legs(self, context) -> np.ndarray:
        """Per leg, True while in a stance started by an early contact (until its lift-off)."""
        return self._state(context)[_EARLY] > 0.5

    def _state(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state_index).get_value()

    # Events.

    def _calc_initialize(self, context, state):
        x = self._state(context).copy()
        x[_TIME] = context.get_time()
        x[_PENDING] = self._command(context, x)
        state.get_mutable_vector(self._state_index).SetFromVector(x)

    def _calc_update(self, context, state):
        x = self._state(context)
        time, pending = context.get_time(), self._command(context, x)
        detected = None
        if (self._early_contact or self._late_contact) and self.detected_contact_input.HasValue(
            context
        ):
            detected = np.asarray(self.detected_contact_input.Eval(context)) > 0.5
        x_next = self._advance(x, time, pending)
        if detected is not None and self._late_contact and self._params.liftoff_max_wait > 0:
            postponed = self._wait_for_support(x, x_next, detected)
            if postponed is not None:
                x_next = self._advance(postponed, time, pending)
        if detected is not None:
            if self._early_contact:
                touching = detected
                if self.swing_reference_input.HasValue(context):
                    # A contact while the swing reference still rises is the foot meeting
                    # an obstacle (a riser) on its way up, not a touchdown.
                    reference_z = np.asarray(self.swing_reference_input.Eval(context))[2::3]
                    touching = detected & (reference_z <= x[_REFERENCE_Z] + 1e-6)
                    x_next[_REFERENCE_Z] = reference_z
                if self.touchdown_gate_input.HasValue(context):
                    # Where the map says the foot is not on the ground (a step's nose, a
                    # riser's face), its contact is no touchdown.
                    touching = touching & (
                        np.asarray(self.touchdown_gate_input.Eval(context)) > 0.5
                    )
                self._touch_down_early(x_next, touching)
            if self._late_contact:
                self._reach_for_late_contact(x_next, detected)
        state.get_mutable_vector(self._state_index).SetFromVector(x_next)

    def _command(self, context, x) -> int:
        if not self.gait_command_input.HasValue(context):
            return int(x[_PENDING])
        value = float(self.gait_command_input.Eval(context)[0])
        index = int(round(value)) if math.isfinite(value) else -1
        if not 0 <= index < len(self._gaits) or abs(value - index) > 1e-6:
            raise ValueError(
                f"gait_scheduler.gait_command: {value} is not an index into the "
                f"scheduler's {len(self._gaits)} gaits"
            )
        return index

    # The schedule (pure functions of the state; the update and the table share them).

    def _advance(self, x, time: float, pending: int) -> np.ndarray:
        """The state at tick `time` from the state x of the previous tick."""
        x = np.array(x, dtype=float)
        active = int(x[_ACTIVE])
        old_phase = x[_PHASE]
        phase = float(np.mod(old_phase + (time - x[_TIME]) * self._rate(x), 1.0))
        held = x[_HELD] > 0.5
        nominal_old = leg_schedule(old_phase, x[_OFFSETS], x[_FRACTIONS])[0]
        nominal_new = leg_schedule(phase, x[_OFFSETS], x[_FRACTIONS])[0]
        contact_old = nominal_old | held
        liftoff = nominal_old & ~nominal_new
        held = held & ~liftoff  # released at the scheduled lift-off
        contact_new = nominal_new | held
        # An early-contact stance ends at the gait's lift-off: the gait's values return.
        restore = (x[_EARLY] > 0.5) & liftoff
        if np.any(restore):
            offsets, fractions = self._gait_segments(active)
            x[_OFFSETS] = np.where(restore, offsets, x[_OFFSETS])
            x[_FRACTIONS] = np.where(restore, fractions, x[_FRACTIONS])
            x[_EARLY] = np.where(restore, 0.0, x[_EARLY])
        x[_REACHING] = np.where(liftoff, 0.0, x[_REACHING])
        # A postponed lift-off's swing ends at the gait's touchdown: the gait's fraction
        # returns there.
        touchdown = ~nominal_old & nominal_new & (x[_WAITED] > 0.5)
        if np.any(touchdown):
            fractions = self._gait_segments(active)[1]
            x[_FRACTIONS] = np.where(touchdown, fractions, x[_FRACTIONS])
            x[_WAITED] = np.where(touchdown, 0.0, x[_WAITED])
        x[_TIME] = time
        x[_PHASE] = phase
        x[_HELD] = held
        x[_PENDING] = pending
        if pending != active and self._switch_allowed(time) and np.all(contact_old | contact_new):
            self._start_gait(x, pending, contact_old, phase)
        return x

    def _gait_segments(self, index: int):
        """(stance_offsets, stance_fractions) of gait `index` (the stand for -1)."""
        if index == _STAND_INDEX:
            return np.zeros(NUM_LEGS), np.ones(NUM_LEGS)
        gait = self._gaits[index]
        return (
            np.asarray(gait.stance_offsets, dtype=float),
            np.asarray(gait.stance_fractions, dtype=float),
        )

    def _touch_down_early(self, x, detected):
        """Applies eq. 9 in place to the legs of tick-state x that are in swing, with
        swing_progress >= early_contact_min_progress, and whose `detected` is True."""
        contact, swing_progress, _ = self._legs(x, reaching=False)
        early = detected & ~contact & (swing_progress >= self._params.early_contact_min_progress)
        if np.any(early):
            # A swing after a postponed lift-off: eq. 9 from the gait's fraction.
            waited = x[_WAITED] > 0.5
            base = np.where(waited, self._gait_segments(int(x[_ACTIVE]))[1], x[_FRACTIONS])
            offsets, fractions, _ = early_contact_segment(x[_PHASE], x[_OFFSETS], base)
            x[_WAITED] = np.where(early, 0.0, x[_WAITED])
            x[_OFFSETS] = np.where(early, offsets, x[_OFFSETS])
            x[_FRACTIONS] = np.where(early, fractions, x[_FRACTIONS])
            x[_EARLY] = np.where(early, 1.0, x[_EARLY])

    def _wait_for_support(self, x, after, detected):
        """None, or a copy of the previous tick's state x in which the legs that lift off
        in `after` (x advanced to this tick) stay in stance through this tick: when a leg
        the gait has in stance after the lift-off senses no contact (it is still reaching
        for a lower tread), lifting off would leave the robot short of support. A postponed
        leg's stance segment starts at the gait's touchdown (an eq. 9 offset is dropped)
        and lasts to this tick; its fraction is lengthened by at most liftoff_max_wait; its
        swing still ends at the gait's touchdown."""
        active = int(x[_ACTIVE])
        if active == _STAND_INDEX or int(after[_ACTIVE]) != active:
            return None  # the stand, or a gait switch: its own rules hold the legs
        before = self._legs(x, reaching=False)[0]
        planned = self._legs(after, reaching=False)[0]
        lifting = before & ~planned
        if not np.any(lifting) or not np.any(planned & ~detected):
            return None
        offsets, fractions = self._gait_segments(active)
        rate = self._rate(x)
        since_touchdown = np.mod(after[_PHASE] - offsets, 1.0)
        lengthened = since_touchdown + 0.5 * self._params.period * rate
        postpone = lifting & (lengthened < fractions + self._params.liftoff_max_wait * rate)
        if not np.any(postpone):
            return None
        x = np.array(x, dtype=float)
        x[_OFFSETS] = np.where(postpone, offsets, x[_OFFSETS])
        x[_FRACTIONS] = np.where(postpone, lengthened, x[_FRACTIONS])
        x[_EARLY] = np.where(postpone, 0.0, x[_EARLY])
        x[_WAITED] = np.where(postpone, 1.0, x[_WAITED])
        return x

    def _reach_for_late_contact(self, x, detected):
        """Paper 3.5, the opposite case, in place on tick-state x: a leg planned in stance
        (stance_progress >= late_contact_min_progress) whose foot senses no contact reaches
        down (reported as a swing at progress 1, no force planned) until it senses one."""
        planned, _, stance_progress = self._legs(x, reaching=False)
        lost = planned & ~detected & (stance_progress >= self._params.late_contact_min_progress)
        x[_REACHING] = np.where(planned & ((x[_REACHING] > 0.5) | lost) & ~detected, 1.0, 0.0)

    def _switch_allowed(self, time: float) -> bool:
        return time >= self._params.start_time - 0.5 * self._params.period

    @staticmethod
    def _boundaries(gait: Gait) -> np.ndarray:
        """The phases of `gait`'s segment boundaries (touchdowns and lift-offs), and 0."""
        offsets = np.asarray(gait.stance_offsets, dtype=float)
        fractions = np.asarray(gait.stance_fractions, dtype=float)
        liftoffs = np.mod(offsets + fractions, 1.0)[fractions < 1.0 - PHASE_TOLERANCE]
        return np.unique(np.round(np.mod(np.concatenate([[0.0], offsets, liftoffs]), 1.0), 12))

    def _start_gait(self, x, index: int, contact_before, old_phase: float):
        """Switches x to gait `index` (module docstring, step 2). The candidate start phases
        are its boundaries and the old phase itself (which keeps the phase of a gait with
        the same pattern exactly, e.g. in a double-support window)."""
        gait = self._gaits[index]
        offsets = np.asarray(gait.stance_offsets, dtype=float)
        fractions = np.asarray(gait.stance_fractions, dtype=float)
        phases = np.append(self._boundaries_of[index], old_phase)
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
        x[_ACTIVE] = index
        x[_PHASE] = start
        x[_CYCLE] = gait.cycle_duration
        x[_OFFSETS] = offsets
        x[_FRACTIONS] = fractions
        x[_HELD] = held[best]
        x[_HOLD_START] = start
        x[_HOLD_LENGTH] = hold_length
        x[_EARLY] = 0.0  # the new gait's values replace eq. 9's
        x[_REACHING] = 0.0
        x[_WAITED] = 0.0

    def _legs(self, x, reaching: bool = True):
        """(contact, swing_progress, stance_progress) of state x, per leg; with `reaching`
        False the planned ones (a leg reaching for a late contact counted in stance)."""
        contact, swing_progress, stance_progress = leg_schedule(
            x[_PHASE], x[_OFFSETS], x[_FRACTIONS]
        )
        held = x[_HELD] > 0.5
        hold_progress = np.clip(np.mod(x[_PHASE] - x[_HOLD_START], 1.0) / x[_HOLD_LENGTH], 0.0, 1.0)
        contact = contact | held
        swing_progress = np.where(held, 0.0, swing_progress)
        stance_progress = np.where(held, hold_progress, stance_progress)
        if reaching:
            lost = x[_REACHING] > 0.5
            contact = contact & ~lost
            swing_progress = np.where(lost, 1.0, swing_progress)
            stance_progress = np.where(lost, 0.0, stance_progress)
        return contact, swing_progress, stance_progress

    def _in_transition(self, x) -> bool:
        return (
            int(x[_PENDING]) != int(x[_ACTIVE])
            or bool(np.any(x[_HELD] > 0.5))
            or bool(np.any(x[_EARLY] > 0.5))
            or bool(np.any(x[_WAITED] > 0.5))
        )

    def _predict_contacts(self, x) -> np.ndarray:
        """Contact at the ticks self._table_ticks after x's tick (horizon_steps x 4).

        Exactly what stepping `_advance` tick by tick would give (the command held, no new
        early touchdown): between events (a switch, the release of a held leg, the lift-off
        of an early-contact leg) only the phase and time move, so the rows there are
        evaluated in closed form and each event tick by `_advance` itself."""
        x = np.array(x, dtype=float)
        pending = int(x[_PENDING])
        targets = np.asarray(self._table_ticks)
        last = int(targets[-1])
        rows = np.zeros((len(targets), NUM_LEGS))
        tick = row = 0
        while row < len(targets):
            event = last + 1
            if self._in_transition(x):
                event = tick + self._ticks_to_event(x, last - tick)
            # The rows before the event see x with only its phase moved.
            end = int(np.searchsorted(targets, event))
            if end > row:
                phases = x[_PHASE] + (targets[row:end] - tick) * self._params.period * self._rate(x)
                nominal = leg_schedule(phases, x[_OFFSETS], x[_FRACTIONS])[0]
                rows[row:end] = nominal | (x[_HELD] > 0.5)
                row = end
            if row < len(targets):
                self._coast(x, event - 1 - tick)
                x = self._advance(x, x[_TIME] + self._params.period, pending)
                tick = event
        return rows

    def _rate(self, x) -> float:
        """Phase advance per second (the stand before start_time does not advance)."""
        return 0.0 if int(x[_ACTIVE]) == _STAND_INDEX else 1.0 / x[_CYCLE]

    def _coast(self, x, steps: int):
        """Advances x in place by `steps` ticks in which nothing but phase and time change."""
        if steps > 0:
            x[_PHASE] = np.mod(x[_PHASE] + steps * self._params.period * self._rate(x), 1.0)
            x[_TIME] += steps * self._params.period

    def _ticks_to_event(self, x, max_steps: int) -> int:
        """The first k in 1..max_steps at which `_advance` would release a held leg, restore
        an early-contact leg's gait values (at its lift-off) or a postponed one's (at its
        touchdown), or switch the gait (the command held);
        max_steps + 1 if none."""
        k = np.arange(max_steps + 1)
        phases = x[_PHASE] + k * self._params.period * self._rate(x)
        nominal = leg_schedule(phases, x[_OFFSETS], x[_FRACTIONS])[0]
        held = x[_HELD] > 0.5
        events = np.any((held | (x[_EARLY] > 0.5)) & nominal[:-1] & ~nominal[1:], axis=1)
        events |= np.any((x[_WAITED] > 0.5) & ~nominal[:-1] & nominal[1:], axis=1)
        if int(x[_PENDING]) != int(x[_ACTIVE]):
            effective = nominal | held
            completes = np.all(effective[:-1] | effective[1:], axis=1)
            events |= completes & self._switch_allowed(x[_TIME] + k[1:] * self._params.period)
        first = np.flatnonzero(events)
        return int(first[0]) + 1 if first.size else max_steps + 1

    # Outputs.

    def _calc_contact(self, context, output):
        output.SetFromVector(self._legs(self._state(context))[0].astype(float))

    def _calc_swing_progress(self, context, output):
        output.SetFromVector(self._legs(self._state(context))[1])

    def _calc_stance_progress(self, context, output):
        output.SetFromVector(self._legs(self._state(context))[2])

    def _gait_fractions(self, x) -> np.ndarray:
        """The active gait's stance fractions (not eq. 9's), 1 in the stand."""
        return self._gait_segments(int(x[_ACTIVE]))[1]

    def _calc_swing_duration(self, context, output):
        x = self._state(context)
        output.SetFromVector((1.0 - self._gait_fractions(x)) * x[_CYCLE])

    def _calc_stance_duration(self, context, output):
        x = self._state(context)
        output.SetFromVector(self._gait_fractions(x) * x[_CYCLE])

    def _calc_contact_table(self, context, output):
        x = self._state(context)
        rows = self._predict_contacts(x)
        # A leg reaching for a late contact gets no force now; the rows after assume it
        # finds the ground (the MPC re-plans when it does).
        rows[0] = self._legs(x)[0]
        output.SetFromVector(rows.reshape(-1))
