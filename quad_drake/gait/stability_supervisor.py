"""The stability supervisor (ours, off by default): the gait pauses while the trunk tips.

While the trotting robot's estimated roll or pitch is farther from the body reference's
than `max_roll_error` / `max_pitch_error`, the supervisor commands the gait scheduler's
stand (gait_command) and a zero velocity. The scheduler makes the switch at its next clean
instant (the swinging legs touch down first, gait_scheduler.py), so no swing is cut
short; then all four legs are planned in stance, and a foot without contact reaches down
for the ground (paper 3.5, the late contact). The trot resumes when, after at least
`min_pause`, both errors have stayed under `resume_error` for `resume_hold`, or at the
latest after `max_pause` (a foot reaching down a riser at its knee's limit may never find
the ground, and a stand that cannot end is no recovery).

Why: on the blind 15 cm flight a fall is well under way 0.6 s before the fall monitor
calls it. In that time the robot stood on at most one loaded foot in 40-80 % of the
samples (against 11 % in climbs) and its roll grew from 0.13 to 0.31 rad (median), while
the trot kept lifting the feet that still held it (docs/stairs.md, round 31). Four feet
on the ground, not two, should stop a roll. Measured, they did not: on the blind climb the
supervisor lost (docs/stairs.md, round 32), so it is off in every scenario.

The errors are taken against the body reference (its desired_state), so a pitched body on
a flight, where the walking plane asks for that pitch, is no error.
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.config_loading import require_non_negative
from quad_drake.common.rotations import roll_pitch_yaw
from quad_drake.common.timing import timed


@dataclasses.dataclass
class StabilitySupervisorParams:
    """Parameters of the stability supervisor (YAML key controller.supervisor).

    max_roll_error, max_pitch_error [rad]: the trot pauses when the estimated roll (pitch)
      is farther than this from the reference's (0 = the supervisor off).
    resume_error [rad]: it resumes once both errors have stayed under this ...
    resume_hold [s]: ... for this long ...
    min_pause [s]: ... and the pause has lasted at least this long.
    max_pause [s]: the trot resumes after this long in any case.
    """

    max_roll_error: float = 0.0
    max_pitch_error: float = 0.0
    resume_error: float = 0.08
    resume_hold: float = 0.2
    min_pause: float = 0.3
    max_pause: float = 1.0

    def validate(self):
        prefix = "controller.supervisor."
        require_non_negative(self, prefix, ("max_roll_error", "max_pitch_error",
                                            "resume_error", "resume_hold", "min_pause",
                                            "max_pause"))
        if self.max_pause < self.min_pause:
            raise ValueError(f"{prefix}max_pause: must be >= min_pause ({self.min_pause} s), "
                             f"got {self.max_pause}")
        if self.enabled and self.resume_error >= min(
                error for error in (self.max_roll_error, self.max_pitch_error) if error > 0):
            raise ValueError(f"{prefix}resume_error: must be below max_roll_error and "
                             f"max_pitch_error, got {self.resume_error}")

    @property
    def enabled(self) -> bool:
        return self.max_roll_error > 0 or self.max_pitch_error > 0


# Layout of the discrete state.
_PAUSED = 0        # 1 while the gait is paused
_PAUSE_START = 1   # time the pause began [s]
_CALM_SINCE = 2    # time since which the robot has been calm in the pause (NaN: not calm)
_PAUSES = 3        # number of pauses so far
_PAUSED_TIME = 4   # total time paused so far [s]
_STATE_SIZE = 5


class StabilitySupervisor(LeafSystem):
    """Pauses the gait (stand, zero velocity) while the trunk's attitude error is large.

    .. pydrake_system::

        name: stability_supervisor
        input_ports:
        - base_state
        - desired_state
        - command
        output_ports:
        - gait_command
        - command
        - statistics

    base_state (13): the estimator's [quaternion wxyz, p_WB, w_WB, v_WB].
    desired_state (12): the body reference now, [roll, pitch, yaw, ...] (the MPC layout).
    command (3): the operator's (vx, vy, wz).
    gait_command (1): `gait_index` while walking, `stand_index` while paused.
    command (3): the operator's while walking, zero while paused.
    statistics (3): [paused (0/1), number of pauses, total time paused [s]].

    gait_command and statistics are computed from the discrete state only (updated every
    `period`, from the estimate and the reference); command is the operator's input passed
    through or zeroed, so the supervisor closes no algebraic loop.
    """

    def __init__(self, *, params: StabilitySupervisorParams, period: float, start_time: float,
                 gait_index: int, stand_index: int):
        super().__init__()
        self.set_name("stability_supervisor")
        self._params = params
        self._period = period
        self._start_time = start_time
        self._gait_index = gait_index
        self._stand_index = stand_index
        initial = np.zeros(_STATE_SIZE)
        initial[_CALM_SINCE] = math.nan
        self._state_index = self.DeclareDiscreteState(initial)
        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.desired_state_input = self.DeclareVectorInputPort("desired_state", 12)
        self.command_input = self.DeclareVectorInputPort("command", 3)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period, 0.0, timed("stability_supervisor")(self._calc_update))
        state_only = {self.discrete_state_ticket(self._state_index)}
        self.gait_command_output = self.DeclareVectorOutputPort(
            "gait_command", 1, self._calc_gait_command, prerequisites_of_calc=state_only)
        self.command_output = self.DeclareVectorOutputPort(
            "command", 3, self._calc_command,
            prerequisites_of_calc=state_only | {self.command_input.ticket()})
        self.statistics_output = self.DeclareVectorOutputPort(
            "statistics", 3, self._calc_statistics, prerequisites_of_calc=state_only)

    def attitude_errors(self, context) -> np.ndarray:
        """|roll error|, |pitch error| [rad] of the estimate against the reference now."""
        rpy = roll_pitch_yaw(self.base_state_input.Eval(context)[0:4])
        desired = self.desired_state_input.Eval(context)[0:2]
        return np.abs([math.remainder(rpy[0] - desired[0], 2 * math.pi),
                       math.remainder(rpy[1] - desired[1], 2 * math.pi)])

    def _calc_update(self, context, state):
        x = np.array(context.get_discrete_state(self._state_index).get_value())
        time = context.get_time()
        params = self._params
        if time < self._start_time:
            return  # the state stays as it is (Drake starts the update from a copy of it)
        if x[_PAUSED] > 0.5:
            x[_PAUSED_TIME] += self._period  # paused since the last tick
        roll_error, pitch_error = self.attitude_errors(context)
        if x[_PAUSED] < 0.5:
            tipping = ((params.max_roll_error > 0 and roll_error > params.max_roll_error)
                       or (params.max_pitch_error > 0 and pitch_error > params.max_pitch_error))
            if tipping:
                x[_PAUSED], x[_PAUSE_START], x[_CALM_SINCE] = 1.0, time, math.nan
                x[_PAUSES] += 1
        else:
            calm = max(roll_error, pitch_error) < params.resume_error
            if not calm:
                x[_CALM_SINCE] = math.nan
            elif math.isnan(x[_CALM_SINCE]):
                x[_CALM_SINCE] = time
            paused_for = time - x[_PAUSE_START]
            if ((calm and time - x[_CALM_SINCE] >= params.resume_hold - 1e-9
                 and paused_for >= params.min_pause - 1e-9)
                    or paused_for >= params.max_pause - 1e-9):
                x[_PAUSED], x[_CALM_SINCE] = 0.0, math.nan
        state.get_mutable_vector(self._state_index).SetFromVector(x)

    def _paused(self, context) -> bool:
        return context.get_discrete_state(self._state_index).get_value()[_PAUSED] > 0.5

    def _calc_gait_command(self, context, output: BasicVector):
        output.SetFromVector([self._stand_index if self._paused(context) else self._gait_index])

    def _calc_command(self, context, output: BasicVector):
        if self._paused(context):
            output.SetFromVector(np.zeros(3))
        else:
            output.SetFromVector(self.command_input.Eval(context))

    def _calc_statistics(self, context, output: BasicVector):
        x = context.get_discrete_state(self._state_index).get_value()
        output.SetFromVector([x[_PAUSED], x[_PAUSES], x[_PAUSED_TIME]])
