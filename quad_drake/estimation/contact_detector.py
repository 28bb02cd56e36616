"""Foot contact detection (paper section 3.4), feeding early contact (section 3.5, eq. 9).

The paper binarises each foot's pressure sensor with a constant threshold. This detector
does that with hysteresis and a debounce, per leg i (FR, FL, RR, RL), every `period`:

    contact_i switches on  after debounce_on_ticks  consecutive ticks with f_i >= on_threshold,
    contact_i switches off after debounce_off_ticks consecutive ticks with f_i <= off_threshold,

and holds otherwise (off_threshold < on_threshold), so sensor noise around either threshold
cannot make it chatter. f_i is the foot's normal force [N], the raw reading as the paper
uses it.

Two sources of f_i (params.mode):

- "force" (default): the foot pressure sensors (sensors/foot_force.py, input foot_forces).
- "momentum": no foot sensor. A generalized-momentum disturbance observer (De Luca 2003;
  the contact estimator of Bledt et al. 2018 cited in 3.4) on the 12 joint rows of the
  floating-base dynamics, with M, C, g from Pinocchio:

      p = M(q) v,   r_k = K (p_k - offset_k),
      offset_k = offset_{k-1} + dt (tau_k + (h_k + h_{k-1}) / 2 + r_{k-1}),   h = C(q, v)^T v - g(q)

  r estimates the external generalized force on the joint rows, r -> J_C^T f (each leg's rows
  only see that leg's foot), with first-order dynamics r_k = (1 - K dt) r_{k-1} + K dt tau_ext
  (K = observer_gain). Each leg's foot force in W is f = J_C (J_C^T J_C)^-1 r_leg, J_C the
  3x3 joint block of the world-aligned Jacobian of the foot sphere's lowest point (foot
  centre minus foot_radius along z_W), and f_i is its z component (the normal of level
  ground and stair treads; not clipped, so model error may make it slightly negative).
  tau is the joint torque actually applied over the last period (after the PD of the
  motor drivers and the actuator limits); the sample read at tick k is taken as the torque
  of the interval ending there (Drake's zero-order hold of a discrete command). The first
  tick warm-starts the observer at rest (r = -(tau + h)), so a robot standing still starts
  with its true foot forces; after a transient r converges with time constant 1 / K.
  The model's joints are frictionless and without rotor inertia; any such effect in the
  plant appears as foot force.

Everything lives in the Context's discrete state; the outputs are views of it.
"""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.rotations import rotation_from_quaternion
from quad_drake.common.timing import timed

NUM_LEGS = 4
NUM_JOINTS = 12
BASE_STATE_SIZE = 13
"""base_state layout: quaternion wxyz (4), p_WB (3), w_WB in W (3), v_WB in W (3)."""
MODES = ("force", "momentum")


@dataclasses.dataclass
class ContactDetectorParams:
    """Parameters of the contact detector (YAML key controller.contact).

    mode: "force" (threshold the foot pressure sensors, paper 3.4) or "momentum" (threshold
        the foot forces estimated by a generalized-momentum observer; no foot sensor).
    on_threshold [N]: normal force at or above which a foot counts as touching.
    off_threshold [N]: normal force at or below which a touching foot counts as lifted
        (< on_threshold; the gap is the hysteresis).
    debounce_on_ticks, debounce_off_ticks [-]: consecutive ticks beyond the threshold needed
        to switch on / off (1 = at the first tick beyond it). Touchdown is kept fast for
        early contact; one extra tick on the way off rides over impact bounces.
    observer_gain [1/s]: K of the momentum observer (mode "momentum"); 1 / K is its time
        constant; observer_gain * period must be <= 1.
    """

    mode: str = "force"
    on_threshold: float = 25.0
    off_threshold: float = 10.0
    debounce_on_ticks: int = 1
    debounce_off_ticks: int = 2
    observer_gain: float = 100.0

    def validate(self):
        if self.mode not in MODES:
            raise ValueError(
                f"controller.contact.mode: unknown mode {self.mode!r} "
                f"(choose one of {', '.join(MODES)})"
            )
        if not (math.isfinite(self.on_threshold) and self.on_threshold > 0):
            raise ValueError(
                f"controller.contact.on_threshold: must be > 0 N, got {self.on_threshold}"
            )
        if not (math.isfinite(self.off_threshold) and self.off_threshold >= 0):
            raise ValueError(
                f"controller.contact.off_threshold: must be >= 0 N, got {self.off_threshold}"
            )
        if not self.off_threshold < self.on_threshold:
            raise ValueError(
                f"controller.contact.off_threshold: must be < on_threshold "
                f"({self.on_threshold} N), got {self.off_threshold}"
            )
        for key in ("debounce_on_ticks", "debounce_off_ticks"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(
                    f"controller.contact.{key}: must be an integer >= 1, got {value!r}"
                )
        if not (math.isfinite(self.observer_gain) and self.observer_gain > 0):
            raise ValueError(
                f"controller.contact.observer_gain: must be > 0 1/s, got {self.observer_gain}"
            )


# Layout of the momentum observer's discrete state.
_OFFSET = slice(0, 12)  # p_0 + integral of (tau + h + r), joint rows
_RESIDUAL = slice(12, 24)  # r at the last tick
_BIAS = slice(24, 36)  # h = C^T v - g at the last tick
_STARTED = 36  # 1 once the observer has been initialised
_OBSERVER_SIZE = 37


class ContactDetector(LeafSystem):
    """Binary foot contact from thresholded foot forces (see module docstring; paper 3.4).

    .. pydrake_system::

        name: contact_detector
        input_ports:
        - foot_forces
        - joint_positions
        - joint_velocities
        - joint_torques
        - base_state
        output_ports:
        - contact
        - contact_force_filtered

    Every per-leg vector is ordered FR, FL, RR, RL; joint vectors are in project order
    (FR_hip, FR_thigh, FR_calf, FL_hip, ...). All ports exist in both modes; only the mode's
    inputs are read (the others may stay unconnected).

    foot_forces (4) [N]: the foot sensors' normal forces (mode "force").
    joint_positions (12) [rad], joint_velocities (12) [rad/s], joint_torques (12) [N m],
      base_state (13): the momentum observer's inputs (mode "momentum"); joint_torques are
      those applied to the joints (inside the controller: the motor drivers' law
      clip(kp (q_des - q) + kd (v_des - v) + tau_ff, +-torque_limits) on the motor command
      and the encoders), base_state is quaternion wxyz, p_WB, w_WB in W, v_WB in W of the
      floating base (the estimator's base_state).
    contact (4): 1 contact, 0 none, after the update of the last tick.
    contact_force_filtered (4) [N]: the force the thresholds were applied to at the last
      tick (the sensor reading, or the observer's estimate).

    Both outputs are the discrete state (no direct feedthrough). In mode "force" an
    initialization event sets contact = (f >= on_threshold) from the first reading (no
    debounce); in mode "momentum" the observer starts at the first periodic tick (its inputs
    come from other systems' state, which is only valid after their own initialization)
    and contact is 0 until then.
    """

    def __init__(self, *, robot, params: ContactDetectorParams, period: float = CONTROL_PERIOD):
        super().__init__()
        self._period = period
        if params.observer_gain * period > 1.0:
            raise ValueError(
                f"controller.contact.observer_gain: observer_gain * controller.period must be "
                f"<= 1 (gain <= {1.0 / period:g} 1/s at period {period}), "
                f"got {params.observer_gain}"
            )
        params.validate()
        self.set_name("contact_detector")
        self._robot = robot
        self._params = params
        self._momentum = params.mode == "momentum"
        if self._momentum:
            self._setup_momentum_model(robot)

        self.foot_forces_input = self.DeclareVectorInputPort("foot_forces", NUM_LEGS)
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions", NUM_JOINTS)
        self.joint_velocities_input = self.DeclareVectorInputPort("joint_velocities", NUM_JOINTS)
        self.joint_torques_input = self.DeclareVectorInputPort("joint_torques", NUM_JOINTS)
        self.base_state_input = self.DeclareVectorInputPort("base_state", BASE_STATE_SIZE)

        self._contact_index = self.DeclareDiscreteState(NUM_LEGS)
        self._force_index = self.DeclareDiscreteState(NUM_LEGS)
        # Consecutive ticks each leg's force has been beyond the threshold that would
        # switch its contact.
        self._count_index = self.DeclareDiscreteState(NUM_LEGS)
        self._observer_index = self.DeclareDiscreteState(_OBSERVER_SIZE)

        if not self._momentum:
            self.DeclareInitializationDiscreteUpdateEvent(self._calc_initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            self._period, 0.0, timed("contact_detector")(self._calc_update)
        )

        self.contact_output = self.DeclareStateOutputPort("contact", self._contact_index)
        self.contact_force_filtered_output = self.DeclareStateOutputPort(
            "contact_force_filtered", self._force_index
        )

    @property
    def params(self) -> ContactDetectorParams:
        return self._params

    # Events.

    def _calc_initialize(self, context, discrete_state):
        force = np.asarray(self.foot_forces_input.Eval(context), dtype=float)
        self._write_start(discrete_state, force)

    def _write_start(self, discrete_state, force):
        discrete_state.get_mutable_vector(self._force_index).SetFromVector(force)
        discrete_state.get_mutable_vector(self._contact_index).SetFromVector(
            (force >= self._params.on_threshold).astype(float)
        )
        discrete_state.get_mutable_vector(self._count_index).SetZero()

    def _calc_update(self, context, discrete_state):
        if self._momentum:
            raw = self._observe(context, discrete_state)
            if raw is None:  # first tick: the observer has just been started
                return
        else:
            raw = np.asarray(self.foot_forces_input.Eval(context), dtype=float)
        force = raw
        contact, count = hysteresis_step(
            context.get_discrete_state(self._contact_index).get_value(),
            context.get_discrete_state(self._count_index).get_value(),
            force,
            self._params,
        )
        discrete_state.get_mutable_vector(self._force_index).SetFromVector(force)
        discrete_state.get_mutable_vector(self._contact_index).SetFromVector(contact)
        discrete_state.get_mutable_vector(self._count_index).SetFromVector(count)

    # Momentum observer.

    def _setup_momentum_model(self, robot):
        import pinocchio

        model = robot.pinocchio_model
        self._pin = pinocchio
        self._model = model
        self._data = model.createData()  # scratch space for the computations, not state
        self._v_rows = np.asarray(robot.pinocchio_v_joints)
        self._q_rows = np.asarray(robot.pinocchio_q_joints)
        self._foot_frames = [model.getFrameId(name) for name in robot.foot_frame_names]
        self._foot_radius = robot.foot_radius

    def _observe(self, context, discrete_state):
        """One observer tick; the estimated vertical foot forces (4), or None on the first
        tick (which only starts the observer and the contact flags)."""
        pin = self._pin
        q, v, R_WB = self._pinocchio_state(context)
        tau = np.asarray(self.joint_torques_input.Eval(context), dtype=float)
        rows = self._v_rows
        model, data = self._model, self._data
        M = pin.crba(model, data, q)
        momentum = np.triu(M) @ v + np.triu(M, 1).T @ v
        coriolis = pin.computeCoriolisMatrix(model, data, q, v)
        gravity = pin.computeGeneralizedGravity(model, data, q)
        h = coriolis[:, rows].T @ v - gravity[rows]
        p = momentum[rows]

        x = context.get_discrete_state(self._observer_index).get_value()
        dt = self._period
        gain = self._params.observer_gain
        if x[_STARTED] < 0.5:
            residual = -(tau + h)  # at rest: dp/dt = 0
            offset = p - residual / gain
        else:
            offset = x[_OFFSET] + dt * (tau + 0.5 * (h + x[_BIAS]) + x[_RESIDUAL])
            residual = gain * (p - offset)
        x_next = np.empty(_OBSERVER_SIZE)
        x_next[_OFFSET] = offset
        x_next[_RESIDUAL] = residual
        x_next[_BIAS] = h
        x_next[_STARTED] = 1.0
        discrete_state.get_mutable_vector(self._observer_index).SetFromVector(x_next)

        force = self._vertical_forces(q, residual)
        if x[_STARTED] < 0.5:
            self._write_start(discrete_state, force)
            return None
        return force

    def _pinocchio_state(self, context):
        base = np.asarray(self.base_state_input.Eval(context), dtype=float)
        quaternion_wxyz = base[0:4] / np.linalg.norm(base[0:4])
        R_WB = rotation_from_quaternion(quaternion_wxyz)
        q = np.zeros(self._model.nq)
        q[0:3] = base[4:7]
        q[3:6] = quaternion_wxyz[1:4]
        q[6] = quaternion_wxyz[0]
        q[self._q_rows] = self.joint_positions_input.Eval(context)
        v = np.zeros(self._model.nv)
        v[0:3] = R_WB.T @ base[10:13]
        v[3:6] = R_WB.T @ base[7:10]
        v[self._v_rows] = self.joint_velocities_input.Eval(context)
        return q, v, R_WB

    def foot_point_jacobians(self, q) -> np.ndarray:
        """World-aligned Jacobians (4 x 3 x nv, Pinocchio's v) of each foot sphere's lowest
        point (foot centre - foot_radius z_W) at Pinocchio configuration q (mode
        "momentum" only; for tests and tools)."""
        pin = self._pin
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        offset = np.array([0.0, 0.0, -self._foot_radius])
        skew = np.array(
            [
                [0.0, -offset[2], offset[1]],
                [offset[2], 0.0, -offset[0]],
                [-offset[1], offset[0], 0.0],
            ]
        )
        jacobians = np.empty((NUM_LEGS, 3, model.nv))
        for leg, frame in enumerate(self._foot_frames):
            J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            jacobians[leg] = J[:3] - skew @ J[3:]  # v_C = v_F + w x offset
        return jacobians

    def _vertical_forces(self, q, residual) -> np.ndarray:
        jacobians = self.foot_point_jacobians(q)
        forces = np.empty(NUM_LEGS)
        for leg in range(NUM_LEGS):
            columns = self._v_rows[3 * leg : 3 * leg + 3]
            J = jacobians[leg][:, columns]  # 3x3: foot point velocity in W per joint rate
            r_leg = residual[3 * leg : 3 * leg + 3]
            # J^T f = r (least squares, truncating the singular direction of a straight
            # knee).
            f_W = np.linalg.lstsq(J.T, r_leg, rcond=1e-6)[0]
            forces[leg] = f_W[2]
        return forces


def hysteresis_step(contact, count, force, params: ContactDetectorParams):
    """One tick of the per-leg hysteresis and debounce (module docstring).

    contact (4, 0/1), count (4, consecutive ticks beyond the switching threshold) and force
    (4) [N]; returns the next (contact, count)."""
    contact = np.asarray(contact) > 0.5
    force = np.asarray(force, dtype=float)
    beyond = np.where(contact, force <= params.off_threshold, force >= params.on_threshold)
    count = np.where(beyond, np.asarray(count) + 1.0, 0.0)
    needed = np.where(contact, params.debounce_off_ticks, params.debounce_on_ticks)
    switch = count >= needed
    contact = np.where(switch, ~contact, contact)
    count = np.where(switch, 0.0, count)
    return contact.astype(float), count
