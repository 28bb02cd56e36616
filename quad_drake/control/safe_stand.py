"""The safe stand (F9): when a solver has failed for too long, the legs stop following the
locomotion controller and stand.

The MPC's failure path keeps its last plan, shifted (control/convex_mpc.py), which runs out
after the horizon; the WBIC's falls back to the MPC's forces (control/whole_body_controller.py).
Both are bridges, not states to walk in. `SafeStandSupervisor` measures each solver's
outage, the time since its last success, and once one exceeds `max_solver_outage` it latches
a handover: from then on its motor command is the joint-space stand of
control/stand_controller.py, the feet moving over `transition` from where they are (in the
base frame) to the nominal stance, with the stand's gains and the weight-carrying
feed-forward torque. The handover is for the rest of the run (a real robot waits for its
operator), and the report lists it.
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.timing import timed
from quad_drake.control import motor_command
from quad_drake.control.stand_controller import StandControllerParams, stand_command
from quad_drake.robot.leg_kinematics import foot_positions_in_base
from quad_drake.robot.model import Robot

CAUSES = ("", "mpc", "wbic")
"""The status output's cause codes: 0 no handover, 1 the MPC's solves, 2 the WBIC's QP."""

STATUS_NAMES = (
    "handover_time",
    "cause",
    "outage_at_handover",
    "mpc_longest_outage",
    "wbic_longest_outage",
)
"""The status output: [handover time [s] (-1: none), cause (CAUSES index), the outage at
handover [s], the longest MPC outage [s], the longest WBIC outage [s]]."""

STATUS_SIZE = len(STATUS_NAMES)


@dataclasses.dataclass
class SafeStandParams:
    """(YAML key controller.safe_stand) max_solver_outage [s]: how long the MPC's solves or
    the WBIC's QP may fail in a row before the safe stand takes over (at most the MPC's
    horizon, after which its kept plan has no rows left); transition [s]: the feet's move
    to the nominal stance."""

    max_solver_outage: float = parameter(0.2, greater_than=0.0, unit="s")
    transition: float = parameter(0.3, greater_than=0.0, unit="s")

    def validate(self, prefix: str = "controller.safe_stand."):
        validate_fields(self, prefix)


@dataclasses.dataclass
class SolverWatch:
    """One solver's counters as last seen and the time [s] of its last success."""

    attempts: float
    failures: float
    last_success: float


def watch_solver(watch: SolverWatch, attempts: float, failures: float, time: float):
    """(the updated watch, the outage [s] now): a success is an attempt since the last
    look that did not fail."""
    new_attempts, new_failures = attempts - watch.attempts, failures - watch.failures
    last_success = time if new_attempts > new_failures else watch.last_success
    return SolverWatch(attempts, failures, last_success), time - last_success


class SafeStandSupervisor(LeafSystem):
    """Passes the locomotion controller's motor command on until a solver's outage exceeds
    params.max_solver_outage, then stands (module docstring).

    .. pydrake_system::

        name: safe_stand
        input_ports:
        - locomotion_command
        - joint_positions
        - mpc_statistics
        - wbic_statistics (optional)
        output_ports:
        - motor_command
        - status

    locomotion_command (60): the legs' motor command (control/motor_command.py).
    joint_positions (12): project order. mpc_statistics (2): [solves, failures] of
    ConvexMpc; wbic_statistics (3): [ticks, fallbacks, saturated] of WholeBodyController
    (unconnected: not watched). motor_command (60): the locomotion command, or after the
    handover the stand's. status (STATUS_SIZE): see STATUS_NAMES.
    """

    def __init__(
        self, *, robot: Robot, params: SafeStandParams, stand: StandControllerParams, period: float
    ):
        super().__init__()
        params.validate()
        self.set_name("safe_stand")
        self._robot = robot
        self._params = params
        self._stand = stand
        size = motor_command.MOTOR_COMMAND_SIZE
        self.locomotion_command_input = self.DeclareVectorInputPort("locomotion_command", size)
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", 12)
        self.mpc_statistics_input = self.DeclareVectorInputPort("mpc_statistics", 2)
        self.wbic_statistics_input = self.DeclareVectorInputPort("wbic_statistics", 3)
        # [attempts, failures, last success] per solver (MPC, WBIC).
        self._watches = self.DeclareDiscreteState(np.zeros(6))
        self._status = self.DeclareDiscreteState(np.array([-1.0, 0.0, 0.0, 0.0, 0.0]))
        self._start_feet = self.DeclareDiscreteState(12)  # p_BF at the handover
        self._stand_command = self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, timed("safe_stand")(self._calc_update))
        self.motor_command_output = self.DeclareVectorOutputPort(
            "motor_command",
            size,
            self._calc_motor_command,
            prerequisites_of_calc={self.xd_ticket(), self.locomotion_command_input.ticket()},
        )
        self.status_output = self.DeclareStateOutputPort("status", self._status)

    def _calc_update(self, context, state):
        time = context.get_time()
        watches = context.get_discrete_state(self._watches).get_value().reshape(2, 3)
        status = context.get_discrete_state(self._status).get_value().copy()
        counters = [self.mpc_statistics_input.Eval(context)[:2]]
        if self.wbic_statistics_input.HasValue(context):
            counters.append(self.wbic_statistics_input.Eval(context)[:2])
        updated, outages = watches.copy(), [0.0, 0.0]
        for index, (attempts, failures) in enumerate(counters):
            watch, outages[index] = watch_solver(
                SolverWatch(*watches[index]), attempts, failures, time
            )
            updated[index] = [watch.attempts, watch.failures, watch.last_success]
        status[3:5] = np.maximum(status[3:5], outages)
        state.get_mutable_vector(self._watches).SetFromVector(updated.reshape(-1))
        if status[0] < 0 and max(outages) > self._params.max_solver_outage:
            cause = int(np.argmax(outages))
            status[0:3] = [time, cause + 1, outages[cause]]
            q = self.joint_positions_input.Eval(context)
            state.get_mutable_vector(self._start_feet).SetFromVector(
                foot_positions_in_base(self._robot, q).reshape(-1)
            )
        state.get_mutable_vector(self._status).SetFromVector(status)
        if status[0] >= 0:
            start = state.get_vector(self._start_feet).get_value().reshape(4, 3)
            transition = self._params.transition
            state.get_mutable_vector(self._stand_command).SetFromVector(
                stand_command(
                    self._robot,
                    start,
                    self._robot.nominal_p_BF,
                    (time - status[0]) / transition,
                    transition,
                    kp=self._stand.kp,
                    kd=self._stand.kd,
                )
            )

    def _calc_motor_command(self, context, output: BasicVector):
        if context.get_discrete_state(self._status).GetAtIndex(0) < 0:
            output.SetFromVector(self.locomotion_command_input.Eval(context))
        else:
            output.SetFromVector(context.get_discrete_state(self._stand_command).get_value())


def handover_record(status) -> dict | None:
    """The report's record of a handover from the status output's last value, or None."""
    if status[0] < 0:
        return None
    return {
        "component": "safe_stand",
        "action": "stood: the legs left the locomotion controller",
        "time_s": float(status[0]),
        "cause": CAUSES[int(status[1])],
        "outage_s": float(status[2]),
    }
