"""The convex MPC LeafSystem (paper section 2.1, eq. 1-4): re-solves the condensed QP
(control/convex_mpc_problem.py) every mpc.dt, and at once when the gait's contact changes.
The model, its parameters and its solution: control/mpc_model.py.
"""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.time_windows import within
from quad_drake.common.timing import timed
from quad_drake.control.contact_force_limits import ContactForceLimits
from quad_drake.control.convex_mpc_problem import ConvexMpcProblem
from quad_drake.control.mpc_model import FORCE_SIZE, GRAVITY, NUM_LEGS, STATE_SIZE, ConvexMpcParams
from quad_drake.robot.model import Robot


class ConvexMpc(LeafSystem):
    """Convex MPC of the lumped body (paper eq. 1-4): ground reaction forces for the feet.

    .. pydrake_system::

        name: convex_mpc
        input_ports:
        - base_state
        - reference_trajectory
        - foot_positions
        - contact_table
        - contact
        - mass_scale (optional)
        output_ports:
        - foot_forces
        - predicted_trajectory
        - statistics

    Inputs (all vectors, world frame W):
      base_state (12): estimated [roll, pitch, yaw, p_WCom, w_WB, v_WCom]; the position is
          the centre of mass (the caller converts from the base origin).
      reference_trajectory (N*12): the reference states x_ref,1..x_ref,N at t + k dt,
          k = 1..N, row-major (step k's 12 values, then step k+1's).
      foot_positions (12): p_WF of FR, FL, RR, RL (r_i = p_WF,i - p_WCom, held constant over
          the horizon).
      contact_table (N*4): row-major, step-major: step k (over [t + k dt, t + (k+1) dt),
          k = 0..N-1) legs FR, FL, RR, RL; 1 = stance, 0 = swing.
      contact (4): the gait's contact now (its table's row 0): checked every period, the
          table read only when a solve is due.
      mass_scale (1, optional): the weighed mass relative to the model's
          (estimation/mass_estimator.py); the model's mass and inertia are scaled by it.
          Unconnected: 1.
    Outputs:
      foot_forces (12): the plan's force for the current time, step
          floor((t - plan_time) / dt) clipped to the horizon; ground reaction forces ON the
          robot in W, legs FR, FL, RR, RL (fx, fy, fz).
      predicted_trajectory (N*12): the model's states x_1..x_N under the plan, row-major.
      statistics (2): [solves attempted, failures].

    The QP is re-solved every params.dt (offset 0) and once at initialization. On failure
    (solver failure, or any non-finite input or result) the previous plan is kept, shifted
    by the steps elapsed since it was made (normally one: the previous plan's next step),
    and the failure counter is incremented. Before the first successful solve the plan is
    m g / 4 upward on each foot.
    """

    def __init__(
        self,
        *,
        robot: Robot,
        params: ConvexMpcParams,
        force_limits: ContactForceLimits,
        period: float,
        failures=(),
    ):
        """period [s]: the controller's rate, at which a change of the gait's contact is
        checked for (to re-plan at once). failures: (start [s], end [s]) windows in which
        every solve reports failure (an injected fault: the failure path runs)."""
        super().__init__()
        params.validate()
        self.set_name("convex_mpc")
        self._params = params
        self._failures = list(failures)
        self._n = n = params.horizon_steps
        self.problem = ConvexMpcProblem(
            mass=robot.mass,
            inertia_B=params.inertia_scale * robot.trunk_inertia_B,
            params=params,
            force_limits=force_limits,
        )

        self.base_state_input = self.DeclareVectorInputPort("base_state", STATE_SIZE)
        self.reference_trajectory_input = self.DeclareVectorInputPort(
            "reference_trajectory", n * STATE_SIZE
        )
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions", FORCE_SIZE)
        self.contact_table_input = self.DeclareVectorInputPort("contact_table", n * NUM_LEGS)
        self.contact_input = self.DeclareVectorInputPort("contact", NUM_LEGS)
        self.mass_scale_input = self.DeclareVectorInputPort("mass_scale", 1)

        standing = np.tile([0.0, 0.0, robot.mass * GRAVITY / NUM_LEGS], NUM_LEGS * n)
        self._plan = self.DeclareDiscreteState(BasicVector(standing))
        self._plan_time = self.DeclareDiscreteState(1)
        self._predicted = self.DeclareDiscreteState(n * STATE_SIZE)
        self._statistics = self.DeclareDiscreteState(2)  # [solves, failures]
        # The contact table the plan was made for (to re-plan when the gait changes).
        self._plan_contact = self.DeclareDiscreteState(np.ones(n * NUM_LEGS))

        self._solve = timed("convex_mpc")(self._calc_update)
        self.DeclareInitializationDiscreteUpdateEvent(self._solve)
        # Re-plan every dt, and at once when a leg's planned contact changes from what the
        # plan assumed (a touchdown off the dt grid, early contact): a stale plan would give
        # a freshly landed leg no force for up to dt.
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._calc_maybe_replan)

        self.foot_forces_output = self.DeclareVectorOutputPort(
            "foot_forces",
            FORCE_SIZE,
            self._calc_foot_forces,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()},
        )
        self.predicted_trajectory_output = self.DeclareStateOutputPort(
            "predicted_trajectory", self._predicted
        )
        self.statistics_output = self.DeclareStateOutputPort("statistics", self._statistics)

    def _steps_since_plan(self, context) -> int:
        plan_time = context.get_discrete_state(self._plan_time).GetAtIndex(0)
        elapsed = (context.get_time() - plan_time) / self._params.dt
        return min(max(math.floor(elapsed + 1e-6), 0), self._n - 1)

    def _calc_maybe_replan(self, context, state):
        plan_time = context.get_discrete_state(self._plan_time).GetAtIndex(0)
        due = context.get_time() - plan_time >= self._params.dt - 1e-9
        planned = (
            context.get_discrete_state(self._plan_contact)
            .get_value()
            .reshape(self._n, NUM_LEGS)[self._steps_since_plan(context)]
        )
        now = self.contact_input.Eval(context)
        if due or np.any(planned != now):
            self._solve(context, state)

    def _calc_update(self, context, state):
        n = self._n
        x0 = self.base_state_input.Eval(context)
        x_reference = self.reference_trajectory_input.Eval(context).reshape(n, STATE_SIZE)
        p_WF = self.foot_positions_input.Eval(context).reshape(NUM_LEGS, 3)
        contact_table = self.contact_table_input.Eval(context).reshape(n, NUM_LEGS)
        if within(self._failures, context.get_time()):
            self._keep_previous_plan(context, state)
            return
        solution = self.problem.solve(
            x0,
            x_reference,
            p_WF - x0[3:6],
            contact_table,
            float(x0[2]) if np.isfinite(x0[2]) else 0.0,
            mass_scale=(
                float(self.mass_scale_input.Eval(context)[0])
                if self.mass_scale_input.HasValue(context)
                else 1.0
            ),
        )

        if not (
            solution.success
            and np.all(np.isfinite(solution.forces))
            and np.all(np.isfinite(solution.predicted_states))
        ):
            self._keep_previous_plan(context, state)
            return
        state.get_mutable_vector(self._plan).SetFromVector(solution.forces.reshape(-1))
        state.get_mutable_vector(self._plan_contact).SetFromVector(contact_table.reshape(-1))
        state.get_mutable_vector(self._predicted).SetFromVector(
            solution.predicted_states.reshape(-1)
        )
        state.get_mutable_vector(self._plan_time).SetAtIndex(0, context.get_time())
        self._count(context, state, failed=False)

    def _keep_previous_plan(self, context, state):
        """The failure path: the previous plan, shifted by the steps elapsed since it was
        made (its rows for now on), and one more failure counted."""
        shift = self._steps_since_plan(context)
        plan_time = context.get_discrete_state(self._plan_time).GetAtIndex(0)
        state.get_mutable_vector(self._plan).SetFromVector(
            self._shifted(context.get_discrete_state(self._plan).get_value(), shift, FORCE_SIZE)
        )
        state.get_mutable_vector(self._predicted).SetFromVector(
            self._shifted(
                context.get_discrete_state(self._predicted).get_value(), shift, STATE_SIZE
            )
        )
        state.get_mutable_vector(self._plan_time).SetAtIndex(0, plan_time + shift * self._params.dt)
        self._count(context, state, failed=True)

    def _count(self, context, state, *, failed: bool):
        statistics = context.get_discrete_state(self._statistics).get_value().copy()
        statistics += [1, int(failed)]
        state.get_mutable_vector(self._statistics).SetFromVector(statistics)

    def _shifted(self, flat, shift: int, width: int) -> np.ndarray:
        """Rows shift.. of an N x width plan, the last row repeated to keep N rows."""
        rows = np.asarray(flat).reshape(self._n, width)
        index = np.minimum(np.arange(self._n) + shift, self._n - 1)
        return rows[index].reshape(-1)

    def _calc_foot_forces(self, context, output: BasicVector):
        plan = context.get_discrete_state(self._plan).get_value().reshape(self._n, FORCE_SIZE)
        output.SetFromVector(plan[self._steps_since_plan(context)])
