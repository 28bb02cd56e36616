"""Foot contact detection (paper section 3.4), feeding early contact (section 3.5, eq. 9).

The paper binarises each foot's pressure sensor with a constant threshold. This detector
does that with hysteresis and a debounce, per leg i (FR, FL, RR, RL), every `period`:

    contact_i switches on  after debounce_on_ticks  consecutive ticks with f_i >= on_threshold,
    contact_i switches off after debounce_off_ticks consecutive ticks with f_i <= off_threshold,

and holds otherwise (off_threshold < on_threshold), so sensor noise around either threshold
cannot make it chatter. f_i is the foot sensor's normal force [N] (sensors/foot_force.py),
the raw reading as the paper uses it.

Everything lives in the Context's discrete state; the outputs are views of it.
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import LeafSystem

from quad_drake.common.parameters import parameter, validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.timing import timed

NUM_LEGS = 4


@dataclasses.dataclass
class ContactDetectorParams:
    """Parameters of the contact detector (YAML key controller.contact).

    on_threshold [N]: normal force at or above which a foot counts as touching.
    off_threshold [N]: normal force at or below which a touching foot counts as lifted
        (< on_threshold; the gap is the hysteresis).
    debounce_on_ticks, debounce_off_ticks: consecutive ticks beyond the threshold needed to
        switch on / off (1 = at the first tick beyond it). Touchdown is kept fast for early
        contact; one extra tick on the way off rides over impact bounces.
    """

    on_threshold: float = parameter(25.0, greater_than=0.0, unit="N")
    off_threshold: float = parameter(10.0, minimum=0.0, unit="N")
    debounce_on_ticks: int = parameter(1, minimum=1, integer=True)
    debounce_off_ticks: int = parameter(2, minimum=1, integer=True)

    def validate(self, prefix: str = "controller.contact."):
        validate_fields(self, prefix)
        for key in ("debounce_on_ticks", "debounce_off_ticks"):
            if not isinstance(getattr(self, key), int) or isinstance(getattr(self, key), bool):
                raise ValueError(
                    f"{prefix}{key}: must be an integer >= 1, got {getattr(self, key)!r}"
                )
        if not self.off_threshold < self.on_threshold:
            raise ValueError(
                f"{prefix}off_threshold: must be < on_threshold ({self.on_threshold} N), "
                f"got {self.off_threshold}"
            )


class ContactDetector(LeafSystem):
    """Binary foot contact from thresholded foot forces (module docstring; paper 3.4).

    .. pydrake_system::

        name: contact_detector
        input_ports:
        - foot_forces
        output_ports:
        - contact
        - contact_force

    Every per-leg vector is ordered FR, FL, RR, RL.
    foot_forces (4) [N]: the foot sensors' normal forces.
    contact (4): 1 contact, 0 none, after the update of the last tick.
    contact_force (4) [N]: the force the thresholds were applied to at the last tick.

    Both outputs are the discrete state (no direct feedthrough). An initialization event
    sets contact = (f >= on_threshold) from the first reading (no debounce).
    """

    def __init__(self, *, params: ContactDetectorParams, period: float = CONTROL_PERIOD):
        super().__init__()
        params.validate()
        self.set_name("contact_detector")
        self._params = params
        self.foot_forces_input = self.DeclareVectorInputPort("foot_forces", NUM_LEGS)
        self._contact_index = self.DeclareDiscreteState(NUM_LEGS)
        self._force_index = self.DeclareDiscreteState(NUM_LEGS)
        # Consecutive ticks each leg's force has been beyond the threshold that would switch
        # its contact.
        self._count_index = self.DeclareDiscreteState(NUM_LEGS)
        self.DeclareInitializationDiscreteUpdateEvent(self._calc_initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period, 0.0, timed("contact_detector")(self._calc_update)
        )
        self.contact_output = self.DeclareStateOutputPort("contact", self._contact_index)
        self.contact_force_output = self.DeclareStateOutputPort("contact_force", self._force_index)

    def _calc_initialize(self, context, discrete_state):
        force = np.asarray(self.foot_forces_input.Eval(context), dtype=float)
        discrete_state.get_mutable_vector(self._force_index).SetFromVector(force)
        discrete_state.get_mutable_vector(self._contact_index).SetFromVector(
            (force >= self._params.on_threshold).astype(float)
        )
        discrete_state.get_mutable_vector(self._count_index).SetZero()

    def _calc_update(self, context, discrete_state):
        force = np.asarray(self.foot_forces_input.Eval(context), dtype=float)
        contact, count = hysteresis_step(
            context.get_discrete_state(self._contact_index).get_value(),
            context.get_discrete_state(self._count_index).get_value(),
            force,
            self._params,
        )
        discrete_state.get_mutable_vector(self._force_index).SetFromVector(force)
        discrete_state.get_mutable_vector(self._contact_index).SetFromVector(contact)
        discrete_state.get_mutable_vector(self._count_index).SetFromVector(count)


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
