"""Time-based gait scheduler, paper section 3.5 (after Carlo et al. 2018).

A gait (gaits.py) is a cycle duration T and, per leg i, a stance offset sigma_i and a stance
fraction phi_i of the cycle. The scheduler's gait phase p advances by period / T each tick;
leg i is in stance (s_i = 1) while (p - sigma_i) mod 1 < phi_i and in swing (s_i = 0) for
the rest of its cycle. The robot stands (all legs in stance) until `start_time`, then runs
the commanded gait. Legs are ordered FR, FL, RR, RL in every port.

GaitScheduler is the Drake system: its ports, its discrete state (one vector) and its
events. The schedule itself (switching gaits without interrupting a swing, early contact,
paper eq. 9, late contact, the lift-off wait) is pure functions of that vector in
schedule.py, whose docstring gives the rules; the contact table over the MPC horizon is
horizon.py's.
"""

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from quad_drake.common.timing import timed
from quad_drake.gait import horizon, schedule
from quad_drake.gait.gaits import GAIT_NAMES, NUM_LEGS, gait_named
from quad_drake.gait.schedule import ACTIVE, EARLY, FRACTIONS, OFFSETS, PENDING, PHASE, TIME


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


class GaitScheduler(LeafSystem):
    """Planned contact of each leg from the gait and time (paper 3.5; the rules in schedule.py).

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
      params.gait. Takes effect at the next clean instant (schedule.py).
    detected_contact (4): 1 = the foot sensor (contact detector) says contact. Read only
      when built with early_contact=True, and only by the update (no direct feedthrough):
      it ends a swing early (eq. 9, schedule.py). Unconnected: time-based only.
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
        ground (schedule.py; on with controller.early_contact)."""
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
        self._spec = schedule.make_spec(
            self._gaits, params, early_contact=early_contact, late_contact=late_contact
        )
        self._state_index = self.DeclareDiscreteState(
            schedule.initial_state(self._spec, self._default_index)
        )

        self.gait_command_input = self.DeclareVectorInputPort("gait_command", 1)
        self.detected_contact_input = self.DeclareVectorInputPort("detected_contact", NUM_LEGS)
        self.swing_reference_input = self.DeclareVectorInputPort("swing_reference", 3 * NUM_LEGS)
        self.touchdown_gate_input = self.DeclareVectorInputPort("touchdown_gate", NUM_LEGS)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            params.period, 0.0, timed("gait_scheduler")(self._calc_update)
        )

        state_only = {self.discrete_state_ticket(self._state_index)}
        # The legs' (contact, swing progress, stance progress), once per tick for the three
        # outputs that read them.
        self._legs = self.DeclareCacheEntry(
            "legs",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(()),
                calc=lambda context, value: value.set_value(schedule.legs(self._state(context))),
            ),
            prerequisites_of_calc=state_only,
        )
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
        return float(self._state(context)[PHASE])

    def active_gait_index(self, context) -> int:
        """Index into `gaits` of the running gait; -1 while standing before start_time."""
        return int(self._state(context)[ACTIVE])

    @property
    def early_contact(self) -> bool:
        """Whether detected_contact ends swings early (eq. 9)."""
        return self._early_contact

    def stance_offsets(self, context) -> np.ndarray:
        """Per leg, the stance offsets in use: the active gait's, or eq. 9's sigma' for a leg
        in an early-contact stance (all 0 in the stand before start_time)."""
        return self._state(context)[OFFSETS].copy()

    def stance_fractions(self, context) -> np.ndarray:
        """Per leg, the stance fractions in use: the active gait's, or eq. 9's phi'."""
        return self._state(context)[FRACTIONS].copy()

    def early_contact_legs(self, context) -> np.ndarray:
        """Per leg, True while in a stance started by an early contact (until its lift-off)."""
        return self._state(context)[EARLY] > 0.5

    def _state(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state_index).get_value()

    # Events.

    def _calc_initialize(self, context, state):
        x = self._state(context).copy()
        x[TIME] = context.get_time()
        x[PENDING] = self._command(context, x)
        state.get_mutable_vector(self._state_index).SetFromVector(x)

    def _calc_update(self, context, state):
        x = self._state(context)
        time, pending = context.get_time(), self._command(context, x)
        detected = reference_z = touchdown_gate = None
        if (self._early_contact or self._late_contact) and self.detected_contact_input.HasValue(
            context
        ):
            detected = np.asarray(self.detected_contact_input.Eval(context)) > 0.5
            if self._early_contact and self.swing_reference_input.HasValue(context):
                reference_z = np.asarray(self.swing_reference_input.Eval(context))[2::3]
            if self._early_contact and self.touchdown_gate_input.HasValue(context):
                touchdown_gate = np.asarray(self.touchdown_gate_input.Eval(context)) > 0.5
        x_next = schedule.update(
            self._spec,
            x,
            time,
            pending,
            detected=detected,
            reference_z=reference_z,
            touchdown_gate=touchdown_gate,
        )
        state.get_mutable_vector(self._state_index).SetFromVector(x_next)

    def _command(self, context, x) -> int:
        if not self.gait_command_input.HasValue(context):
            return int(x[PENDING])
        value = float(self.gait_command_input.Eval(context)[0])
        index = int(round(value)) if math.isfinite(value) else -1
        if not 0 <= index < len(self._gaits) or abs(value - index) > 1e-6:
            raise ValueError(
                f"gait_scheduler.gait_command: {value} is not an index into the "
                f"scheduler's {len(self._gaits)} gaits"
            )
        return index

    # Outputs.

    def _calc_contact(self, context, output):
        output.SetFromVector(self._legs.Eval(context)[0].astype(float))

    def _calc_swing_progress(self, context, output):
        output.SetFromVector(self._legs.Eval(context)[1])

    def _calc_stance_progress(self, context, output):
        output.SetFromVector(self._legs.Eval(context)[2])

    def _calc_swing_duration(self, context, output):
        output.SetFromVector(schedule.swing_durations(self._spec, self._state(context)))

    def _calc_stance_duration(self, context, output):
        output.SetFromVector(schedule.stance_durations(self._spec, self._state(context)))

    def _calc_contact_table(self, context, output):
        rows = horizon.contact_table(self._spec, self._state(context))
        output.SetFromVector(rows.reshape(-1))
