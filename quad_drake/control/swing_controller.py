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

Feet positions and velocities come from the leg kinematics (robot/leg_kinematics.py, tested
against Pinocchio) on the estimated state: the WBIC's, to rounding. The math is compiled
(`swing_tick`, `plan_rows`); `plan_swing` is its pure form for tests.
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from quad_drake.common.compiled import kernel
from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.common.small_linalg import matvec
from quad_drake.common.timing import timed
from quad_drake.control.swing_trajectory import reach_rows, swing_rows
from quad_drake.robot.leg_kinematics import leg_kinematics
from quad_drake.robot.model import Robot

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
    p_ref, v_ref, a_ref, latch = plan_rows(
        _kernel_params(params),
        np.ascontiguousarray(p_WF, dtype=float).reshape(4, 3),
        np.ascontiguousarray(v_WF, dtype=float).reshape(4, 3),
        np.asarray(stance, dtype=float),
        np.asarray(was_stance, dtype=float),
        np.ascontiguousarray(latch_previous, dtype=float),
        np.ascontiguousarray(progress, dtype=float),
        np.ascontiguousarray(duration, dtype=float),
        np.ascontiguousarray(footholds, dtype=float).reshape(4, 3),
        np.ascontiguousarray(swing_heights, dtype=float),
        np.ascontiguousarray(lift_fractions, dtype=float),
    )
    return SwingPlan(p_WF=p_WF, v_WF=v_WF, p_ref=p_ref, v_ref=v_ref, a_ref=a_ref, latch=latch)


def _kernel_params(params: SwingParams) -> np.ndarray:
    """[height, touchdown_depth, lift_fraction, reach_speed, stub_distance] (plan_rows')."""
    return np.array(
        [
            params.height,
            params.touchdown_depth,
            params.lift_fraction,
            params.reach_speed,
            params.stub_distance,
        ]
    )


@kernel
def plan_rows(
    params,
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
):
    """plan_swing's math, leg by leg (params: _kernel_params; stance, was_stance 0/1):
    (p_ref, v_ref, a_ref, latch)."""
    touchdown_depth, reach_speed, stub_distance = params[1], params[3], params[4]
    liftoff = np.empty((4, 3))
    swing_start = np.empty(4)
    liftoff_z = np.empty(4)
    p_ref = p_WF.copy()
    v_ref = np.zeros((4, 3))
    a_ref = np.zeros((4, 3))
    for leg in range(4):
        # A swing also starts afresh after a reach: a foot that unloads a tick before its
        # scheduled lift-off reaches down for that tick, and its next swing must not keep
        # the reach's start (the reference would sit at the swing's end from its first
        # tick).
        was_reaching = latch_previous[12 + leg] >= REACHING and progress[leg] < 1.0
        restart = stance[leg] > 0.5 or was_stance[leg] > 0.5 or was_reaching
        # Lift-off latch: a leg in stance, or lifting off now, starts from its foot.
        for k in range(3):
            liftoff[leg, k] = p_WF[leg, k] if restart else latch_previous[3 * leg + k]
        swing_start[leg] = 0.0 if restart else latch_previous[12 + leg]
        # The lift-off height survives a stub restart: the apex stays above it.
        liftoff_z[leg] = p_WF[leg, 2] if restart else latch_previous[16 + leg]
        if stance[leg] > 0.5:
            continue
        target = footholds[leg : leg + 1].copy()
        target[0, 2] -= touchdown_depth
        start = swing_start[leg]
        s_swing = progress[leg]
        apex = max(liftoff_z[leg], target[0, 2]) + swing_heights[leg]
        height = max(apex - max(liftoff[leg, 2], target[0, 2]), 0.0)
        p, v, a = swing_rows(
            liftoff[leg : leg + 1].copy(),
            target,
            np.full(1, height),
            np.full(1, min(max((s_swing - start) / (1.0 - start), 0.0), 1.0)),
            np.full(1, max(duration[leg] * (1.0 - start), 1e-3)),
            np.full(1, STUB_LIFT_FRACTION if start > 0.0 else lift_fractions[leg]),
            RISE_FRACTION,
        )
        if stub_distance > 0:
            lag_x, lag_y = p[0, 0] - p_WF[leg, 0], p[0, 1] - p_WF[leg, 1]
            distance = np.sqrt(lag_x**2 + lag_y**2)
            scale = 1.0 / max(distance, 1e-9)
            speed = v_WF[leg, 0] * lag_x * scale + v_WF[leg, 1] * lag_y * scale
            # Blocked: far behind its reference, not moving towards it, below the apex.
            if (
                distance > stub_distance
                and speed < 0.1
                and p_WF[leg, 2] < apex - 0.02
                and s_swing < 1.0 - RISE_FRACTION
            ):
                liftoff[leg] = p_WF[leg]
                liftoff[leg, 0] -= lag_x / distance * STUB_BACKOFF
                liftoff[leg, 1] -= lag_y / distance * STUB_BACKOFF
                swing_start[leg] = s_swing
        if progress[leg] >= 1.0:
            # The reach holds the xy where it began (latched as the leg's swing start,
            # marked by a start progress of REACHING).
            if swing_start[leg] < REACHING:
                liftoff[leg] = p_WF[leg]
                swing_start[leg] = REACHING
            p, v, a = reach_rows(
                p_WF[leg : leg + 1].copy(), reach_speed, liftoff[leg : leg + 1, 0:2].copy()
            )
        p_ref[leg] = p[0]
        v_ref[leg] = v[0]
        a_ref[leg] = a[0]
    latch = np.empty(LATCH_SIZE)
    latch[0:12] = liftoff.reshape(12)
    latch[12:16] = swing_start
    latch[16:20] = liftoff_z
    return p_ref, v_ref, a_ref, latch


@kernel
def swing_tick(
    params,
    leg_geometry,
    base,
    joint_positions,
    joint_velocities,
    contact,
    was_stance,
    latch_previous,
    progress,
    duration,
    footholds,
    heights,
    fractions,
):
    """One tick of SwingController from its inputs and state: (ok, p_WF, v_WF, p_ref,
    v_ref, a_ref, latch); ok false (the rest unset) when an input or the result is not
    finite or the quaternion is zero. The feet come from the leg kinematics on the base
    state; heights <= 0 and fractions < 0 are params' (module docstring)."""
    p_WF = np.zeros((4, 3))
    v_WF = np.zeros((4, 3))
    total = (
        np.sum(base)
        + np.sum(joint_positions)
        + np.sum(joint_velocities)
        + np.sum(progress)
        + np.sum(duration)
        + np.sum(footholds)
        + np.sum(heights)
        + np.sum(fractions)
        + np.sum(contact)
    )
    norm = np.sqrt(np.sum(base[0:4] ** 2))
    if not (np.isfinite(total) and norm > 1e-9):
        return False, p_WF, v_WF, p_WF, v_WF, v_WF, latch_previous
    R_WB = rotation_from_quaternion(base[0:4].copy())
    w_W = base[7:10]
    p_BF, J = leg_kinematics(
        joint_positions, leg_geometry[0], leg_geometry[1], leg_geometry[2], leg_geometry[3]
    )
    for leg in range(4):
        # p_WF = p_WB + R p_BF; v_WF = v_WB + w x (R p_BF) + R J qdot_leg.
        r_W = matvec(R_WB, p_BF[leg].copy())
        v_B = matvec(J[leg], joint_velocities[3 * leg : 3 * leg + 3].copy())
        v_rel_W = matvec(R_WB, v_B)
        for k in range(3):
            p_WF[leg, k] = base[4 + k] + r_W[k]
        v_WF[leg, 0] = base[10] + w_W[1] * r_W[2] - w_W[2] * r_W[1] + v_rel_W[0]
        v_WF[leg, 1] = base[11] + w_W[2] * r_W[0] - w_W[0] * r_W[2] + v_rel_W[1]
        v_WF[leg, 2] = base[12] + w_W[0] * r_W[1] - w_W[1] * r_W[0] + v_rel_W[2]
    swing_heights = np.empty(4)
    lift_fractions = np.empty(4)
    stance = np.empty(4)
    for leg in range(4):
        swing_heights[leg] = heights[leg] if heights[leg] > 0 else params[0]
        lift_fractions[leg] = (
            min(fractions[leg], MAX_LIFT_FRACTION) if fractions[leg] >= 0 else params[2]
        )
        stance[leg] = 1.0 if contact[leg] > 0.5 else 0.0
    p_ref, v_ref, a_ref, latch = plan_rows(
        params,
        p_WF,
        v_WF,
        stance,
        was_stance,
        latch_previous,
        progress,
        duration,
        footholds.copy().reshape(4, 3),
        swing_heights,
        lift_fractions,
    )
    finite = np.isfinite(np.sum(p_ref) + np.sum(v_ref) + np.sum(a_ref))
    return finite, p_WF, v_WF, p_ref, v_ref, a_ref, latch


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
        self._kernel_params = _kernel_params(params)
        self._leg_geometry = robot.leg_geometry
        self._unset = np.full(4, -1.0)  # an unconnected swing_heights or lift fractions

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
        latch = context.get_discrete_state(self._latch).get_value()
        ok, p_WF, v_WF, p_ref, v_ref, a_ref, latch_next = swing_tick(
            self._kernel_params,
            self._leg_geometry,
            self.base_state_input.Eval(context),
            self.joint_positions_input.Eval(context),
            self.joint_velocities_input.Eval(context),
            self.contact_input.Eval(context),
            context.get_discrete_state(self._previous_contact).get_value(),
            latch,
            self.swing_progress_input.Eval(context),
            self.swing_duration_input.Eval(context),
            self.footholds_input.Eval(context),
            self.swing_heights_input.Eval(context)
            if self.swing_heights_input.HasValue(context)
            else self._unset,
            self.swing_lift_fractions_input.Eval(context)
            if self.swing_lift_fractions_input.HasValue(context)
            else self._unset,
        )
        if not ok:
            return self._no_plan(context, latch)
        return SwingPlan(
            p_WF=p_WF, v_WF=v_WF, p_ref=p_ref, v_ref=v_ref, a_ref=a_ref, latch=latch_next
        )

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
