"""The swing legs' foot references (paper 3.5 and 3.7, and our stairs reflexes), for either
torque law (control/whole_body_controller.py or control/leg_controller.py).

Per swing leg, each tick:
1. Lift-off latch: a leg in stance (or lifting off now, or ending a reach) starts its swing
   from where its foot is.
2. Swing profile (control/swing_trajectory.py): from the latched point to the foothold
   lowered by touchdown_depth, apex `height` above the higher end (or the footstep planner's
   swing_heights), MIT's three-point curve, with lift fractions (the foot rises before it
   moves: the footstep planner's swing_lift_fractions).
3. Stumble restart (stub_distance > 0): a foot that lags its reference horizontally by more
   than stub_distance, not moving towards it, below the apex, before its descent, has hit
   something it cannot see (a riser): from the next tick its swing restarts from where it is
   (backed off by STUB_BACKOFF), over the rest of the swing, rising first.
4. Reach-down (paper 3.5, the opposite case of early contact): a leg the gait has in stance
   that senses no contact (swing_progress 1) moves its foot straight down at reach_speed
   over the point where the reach began.

Feet positions and velocities come from Pinocchio (control/wbic/dynamics.py) on the
estimated state, exactly as the WBIC sees them.
"""

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.timing import timed
from quad_drake.control.wbic.dynamics import RobotDynamics
from quad_drake.robot.model import Robot
from tests.reference.swing_trajectory import latch_liftoff, reach_down, swing_reference

REACHING = 2.0
"""Swing start progress that marks a leg reaching down for a late contact."""

MAX_LIFT_FRACTION = 0.45
"""A lift fraction asked for by the footstep planner is bounded below 0.5: the horizontal
motion needs some of the swing."""

RISE_FRACTION = 0.5
"""The swing foot rises to its apex over this fraction of the swing (and comes down over the
last one): 0.5 is MIT's three-point curve (control/swing_trajectory.py)."""

STUB_BACKOFF = 0.01
"""[m] How far back from the blocked foot a stumble restarts its swing."""

STUB_LIFT_FRACTION = 0.4
"""The lift fraction of a restarted swing (it rises before it moves on)."""

LATCH_SIZE = 20
"""The latch state: lift-off points (4x3), swing start progresses (4: 0 at lift-off, where a
stumble restarted it, or REACHING), lift-off heights (4: the apex stays above them)."""


@dataclasses.dataclass
class SwingParams:
    """The swing foot's profile and reflexes (YAML key controller.swing).

    height [m]: apex above the higher end of the swing (where the footstep planner gives no
        height of its own). touchdown_depth [m]: the reference ends this far below the
        foothold, so a foot that tracks it is on the ground when its stance begins.
    lift_fraction: the foot moves only vertically for this fraction of the swing at each end
        (where the footstep planner gives no fraction of its own).
    reach_speed [m/s]: a leg reaching for a late contact moves its foot down at this speed.
    stub_distance [m]: the stumble restart's lag (0 = off).
    """

    height: float = parameter(0.08, greater_than=0.0, unit="m")
    touchdown_depth: float = parameter(0.005, minimum=0.0, unit="m")
    lift_fraction: float = parameter(0.0, minimum=0.0, less_than=0.5)
    reach_speed: float = parameter(0.3, minimum=0.0, unit="m/s")
    stub_distance: float = parameter(0.0, minimum=0.0, unit="m")

    def validate(self, prefix: str = "controller.swing."):
        validate_fields(self, prefix)
        if not self.touchdown_depth < self.height:
            raise ValueError(
                f"{prefix}touchdown_depth: must be < height ({self.height} m), "
                f"got {self.touchdown_depth!r}"
            )


@dataclasses.dataclass
class SwingPlan:
    """One tick's foot references, world frame, legs FR, FL, RR, RL.

    p_WF, v_WF (4x3): the feet. p_ref, v_ref, a_ref (4x3): their references (a stance foot's
    is itself, at rest). latch (LATCH_SIZE): the latch state after this tick. ok: the inputs
    were finite (else the references are the feet at rest and the latch is kept).
    """

    p_WF: np.ndarray
    v_WF: np.ndarray
    p_ref: np.ndarray
    v_ref: np.ndarray
    a_ref: np.ndarray
    latch: np.ndarray
    ok: bool = True


def plan_swing(
    *,
    params: SwingParams,
    p_WF,
    v_WF,
    stance,
    was_stance,
    latch_previous,
    progress,
    duration,
    footholds,
    swing_heights,
    lift_fractions,
) -> SwingPlan:
    """The swing references and the new latch (module docstring, steps 1-4). p_WF, v_WF,
    footholds: 4x3 [m, m/s]; stance, was_stance: 4 bools; progress in [0, 1] (1: reaching),
    duration [s], swing_heights [m], lift_fractions: 4 each."""
    swing_legs = np.flatnonzero(~stance)
    # A swing also starts afresh after a reach: a foot that unloads a tick before its
    # scheduled lift-off reaches down for that tick, and its next swing must not keep the
    # reach's start (the reference would sit at the swing's end from its first tick).
    was_reaching = (latch_previous[12:16] >= REACHING) & (progress < 1.0)
    restart = stance | was_stance | was_reaching
    liftoff = latch_liftoff(
        latch_previous[:12].reshape(4, 3), p_WF, stance, was_stance | was_reaching
    )
    swing_start = np.where(restart, 0.0, latch_previous[12:16])
    # The lift-off height survives a stub restart: the apex stays above it.
    liftoff_z = np.where(restart, p_WF[:, 2], latch_previous[16:20])
    p_ref = p_WF.copy()
    v_ref = np.zeros((4, 3))
    a_ref = np.zeros((4, 3))
    if swing_legs.size:
        targets_W = footholds.reshape(4, 3)[swing_legs]
        targets_W[:, 2] -= params.touchdown_depth
        start = swing_start[swing_legs]
        s_swing = progress[swing_legs]
        restarted = start > 0.0
        apex = np.maximum(liftoff_z[swing_legs], targets_W[:, 2]) + swing_heights[swing_legs]
        height = np.maximum(apex - np.maximum(liftoff[swing_legs, 2], targets_W[:, 2]), 0.0)
        p_swing, v_swing, a_swing = swing_reference(
            liftoff[swing_legs],
            targets_W,
            height,
            np.clip((s_swing - start) / (1.0 - start), 0.0, 1.0),
            np.maximum(duration[swing_legs] * (1.0 - start), 1e-3),
            lift_fraction=np.where(restarted, STUB_LIFT_FRACTION, lift_fractions[swing_legs]),
            rise_fraction=RISE_FRACTION,
        )
        if params.stub_distance > 0:
            lag = p_swing[:, :2] - p_WF[swing_legs, :2]
            distance = np.sqrt(np.sum(lag**2, axis=1))
            direction = lag / np.maximum(distance, 1e-9)[:, None]
            speed = np.sum(v_WF[swing_legs, :2] * direction, axis=1)
            # Blocked: far behind its reference, not moving towards it, below the apex.
            stubbed = (
                (distance > params.stub_distance)
                & (speed < 0.1)
                & (p_WF[swing_legs, 2] < apex - 0.02)
                & (s_swing < 1.0 - RISE_FRACTION)
            )
            if stubbed.any():
                legs = swing_legs[stubbed]
                back = lag[stubbed] / distance[stubbed, None] * STUB_BACKOFF
                liftoff[legs] = p_WF[legs]
                liftoff[legs, :2] -= back
                swing_start[legs] = s_swing[stubbed]
        reaching = progress[swing_legs] >= 1.0
        if reaching.any():
            # The reach holds the xy where it began (latched as the leg's swing start,
            # marked by a start progress of REACHING).
            legs = swing_legs[reaching]
            began = legs[swing_start[legs] < REACHING]
            liftoff[began] = p_WF[began]
            swing_start[began] = REACHING
            p_reach, v_reach, a_reach = reach_down(
                p_WF[legs], params.reach_speed, hold_xy=liftoff[legs, :2]
            )
            p_swing[reaching], v_swing[reaching], a_swing[reaching] = (p_reach, v_reach, a_reach)
        p_ref[swing_legs] = p_swing
        v_ref[swing_legs] = v_swing
        a_ref[swing_legs] = a_swing
    return SwingPlan(
        p_WF=p_WF,
        v_WF=v_WF,
        p_ref=p_ref,
        v_ref=v_ref,
        a_ref=a_ref,
        latch=np.concatenate([liftoff.reshape(12), swing_start, liftoff_z]),
    )


class SwingController(LeafSystem):
    """Foot references of the swing legs (module docstring; paper 3.5, 3.7).

    .. pydrake_system::

        name: swing_controller
        input_ports:
        - base_state
        - joint_positions
        - joint_velocities
        - contact
        - swing_progress
        - swing_duration
        - footholds
        - swing_heights (optional)
        - swing_lift_fractions (optional)
        output_ports:
        - foot_references
        - swing_reference

    Inputs (world frame W, legs FR, FL, RR, RL): base_state (13) [quaternion wxyz of R_WB,
    p_WB, w_WB in W, v_WB in W]; joint_positions, joint_velocities (12, project order);
    contact (4, 1 = stance); swing_progress (4, in [0, 1]; 1 in stance = reaching down);
    swing_duration (4) [s]; footholds (12) [m]; swing_heights (4) [m]: the apex above the
    higher end, <= 0 (or unconnected) = params.height; swing_lift_fractions (4): < 0 (or
    unconnected) = params.lift_fraction.
    Outputs: foot_references (36): [p_ref (12), v_ref (12), a_ref (12)] of this tick (a
    stance foot's is itself at rest); swing_reference (12): the last update's p_ref (state:
    the gait scheduler reads it without an algebraic loop).
    State: the lift-off latch (LATCH_SIZE), the previous contact (4) and the reference (12),
    updated every period and at initialization (a tick with a non-finite input keeps them).
    """

    def __init__(self, *, robot: Robot, params: SwingParams, period: float = CONTROL_PERIOD):
        super().__init__()
        params.validate()
        self.set_name("swing_controller")
        self._params = params
        self._dynamics = RobotDynamics(robot)

        self.base_state_input = self.DeclareVectorInputPort("base_state", 13)
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", 12)
        self.joint_velocities_input = self.DeclareVectorInputPort("joint_velocities", 12)
        self.contact_input = self.DeclareVectorInputPort("contact", 4)
        self.swing_progress_input = self.DeclareVectorInputPort("swing_progress", 4)
        self.swing_duration_input = self.DeclareVectorInputPort("swing_duration", 4)
        self.footholds_input = self.DeclareVectorInputPort("footholds", 12)
        self.swing_heights_input = self.DeclareVectorInputPort("swing_heights", 4)
        self.swing_lift_fractions_input = self.DeclareVectorInputPort("swing_lift_fractions", 4)

        self._latch = self.DeclareDiscreteState(LATCH_SIZE)
        self._previous_contact = self.DeclareDiscreteState(np.ones(4))
        self._reference = self.DeclareDiscreteState(12)
        self._plan = self.DeclareCacheEntry(
            "swing_plan",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(object()),
                calc=lambda context, value: value.set_value(self.calc_plan(context)),
            ),
        )
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_update)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period, 0.0, timed("swing_controller")(self._calc_update)
        )
        self.foot_references_output = self.DeclareVectorOutputPort(
            "foot_references", 36, self._calc_foot_references
        )
        self.swing_reference_output = self.DeclareStateOutputPort(
            "swing_reference", self._reference
        )

    def calc_plan(self, context) -> SwingPlan:
        """This tick's plan from the inputs and the latch in `context` (not changed)."""
        base = self.base_state_input.Eval(context)
        joint_positions = self.joint_positions_input.Eval(context)
        joint_velocities = self.joint_velocities_input.Eval(context)
        progress = self.swing_progress_input.Eval(context)
        duration = self.swing_duration_input.Eval(context)
        footholds = self.footholds_input.Eval(context)
        latch = context.get_discrete_state(self._latch).get_value()
        heights = (
            self.swing_heights_input.Eval(context)
            if self.swing_heights_input.HasValue(context)
            else np.full(4, -1.0)
        )
        fractions = (
            self.swing_lift_fractions_input.Eval(context)
            if self.swing_lift_fractions_input.HasValue(context)
            else np.full(4, -1.0)
        )
        finite = math.isfinite(
            float(
                np.concatenate(
                    [
                        base,
                        joint_positions,
                        joint_velocities,
                        progress,
                        duration,
                        footholds,
                        heights,
                        fractions,
                    ]
                ).sum()
            )
        )
        try:
            state = self._dynamics.state(base, joint_positions, joint_velocities)
        except ValueError:
            finite = False
        if not finite:
            return self._no_plan(context, latch)
        # (RobotDynamics.feet as it was: the feet's positions and J_F v.)
        J_feet, _, p_WF = self._dynamics._feet(state.q, state.v)
        v_WF = (J_feet @ state.v).reshape(4, 3)
        params = self._params
        plan = plan_swing(
            params=params,
            p_WF=p_WF,
            v_WF=v_WF,
            stance=self.contact_input.Eval(context) > 0.5,
            was_stance=context.get_discrete_state(self._previous_contact).get_value() > 0.5,
            latch_previous=latch,
            progress=progress,
            duration=duration,
            footholds=footholds,
            swing_heights=np.where(np.asarray(heights) > 0, heights, params.height),
            lift_fractions=np.where(
                np.asarray(fractions) >= 0,
                np.minimum(fractions, MAX_LIFT_FRACTION),
                params.lift_fraction,
            ),
        )
        if not math.isfinite(
            float(np.concatenate([plan.p_ref, plan.v_ref, plan.a_ref], axis=None).sum())
        ):
            return self._no_plan(context, latch)
        return plan

    def _no_plan(self, context, latch) -> SwingPlan:
        """The feet at rest where the last reference put them, the latch kept."""
        reference = context.get_discrete_state(self._reference).get_value().reshape(4, 3)
        zero = np.zeros((4, 3))
        return SwingPlan(
            p_WF=reference,
            v_WF=zero,
            p_ref=reference,
            v_ref=zero,
            a_ref=zero,
            latch=latch,
            ok=False,
        )

    def _calc_update(self, context, state):
        plan = self._plan.Eval(context)
        if not plan.ok:
            return
        state.get_mutable_vector(self._latch).SetFromVector(plan.latch)
        state.get_mutable_vector(self._previous_contact).SetFromVector(
            (self.contact_input.Eval(context) > 0.5).astype(float)
        )
        state.get_mutable_vector(self._reference).SetFromVector(plan.p_ref.reshape(12))

    def _calc_foot_references(self, context, output):
        plan = self._plan.Eval(context)
        output.SetFromVector(
            np.concatenate([plan.p_ref.reshape(12), plan.v_ref.reshape(12), plan.a_ref.reshape(12)])
        )
