"""The robot weighs itself while it stands (ours, not the paper's).

The MPC's single rigid body and the whole-body controller's dynamics take the robot's mass
from its model. A robot that carries a payload, or whose model is off (the sweeps draw the
plant's mass +-10 %), then gets the wrong gravity feed-forward: a lighter robot stands and
trots high, a heavier one low, and on stairs a body standing high leaves a hind leg
straight at the knee's limit (docs/perception.md).

While the four feet stand in the weighing window (the last half of the stand before the
gait starts, WINDOW_FRACTION), the estimator averages the foot sensors' summed normal force and the
accelerometer's specific force:

    m_hat = sum_k sum_i f_i,k / sum_k |a_spec,k|,    mass_scale = m_hat / m_model,

the ratio of the averages (less noisy than the average of the ratios; at rest
|a_spec| = g, and while the body still settles its acceleration is in it). The scale is
clamped to [1 - MAX_DEVIATION, 1 + MAX_DEVIATION] and held from the window's end; before,
it is 1 (the model's mass). The MPC scales its mass and inertia by it and the whole-body
controller its mass matrix and bias forces (exact when every link's mass is off by the
same factor, as in the sweeps; a payload on the trunk also moves the centre of mass, which
this does not estimate).
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import LeafSystem

from quad_drake.common.parameters import validate_fields
from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.common.timing import timed
from quad_drake.robot.model import Robot

NUM_LEGS = 4

WINDOW_FRACTION = 0.5
"""The weighing window is the last this fraction of the stand before the gait starts."""

MAX_DEVIATION = 0.3
"""The scale's clamp around 1: a reading farther off is a sensor fault, not a payload."""


@dataclasses.dataclass
class MassEstimatorParams:
    """enabled: weigh the robot while it stands (YAML key controller.mass; off: mass_scale
    stays 1, the model's mass)."""

    enabled: bool = False

    def validate(self, prefix: str = "controller.mass."):
        validate_fields(self, prefix)


class MassEstimator(LeafSystem):
    """The robot's mass relative to its model, weighed while it stands (module docstring).

    .. pydrake_system::

        name: mass_estimator
        input_ports:
        - foot_forces
        - imu_acceleration
        - contact
        output_ports:
        - mass_scale

    foot_forces (4): the foot sensors' normal forces [N]; imu_acceleration (3): the
    accelerometer's specific force [m/s^2]; contact (4): the contact detector's output.
    mass_scale (1): m_hat / m_model, 1 until the window ends.
    """

    def __init__(
        self,
        *,
        robot: Robot,
        params: MassEstimatorParams,
        start_time: float,
        period: float = CONTROL_PERIOD,
    ):
        """start_time [s]: when the gait starts (the stand, and the window, end)."""
        super().__init__()
        self._period = period
        self._window = ((1.0 - WINDOW_FRACTION) * start_time, start_time)
        params.validate()
        self.set_name("mass_estimator")
        self._params = params
        self._model_mass = robot.mass
        self.foot_forces_input = self.DeclareVectorInputPort("foot_forces", NUM_LEGS)
        self.imu_acceleration_input = self.DeclareVectorInputPort("imu_acceleration", 3)
        self.contact_input = self.DeclareVectorInputPort("contact", NUM_LEGS)
        # [summed force, summed |specific force|, samples] over the window, and the scale.
        self._sums = self.DeclareDiscreteState(3)
        self._scale = self.DeclareDiscreteState(np.ones(1))
        if params.enabled:
            self.DeclarePeriodicDiscreteUpdateEvent(
                self._period, 0.0, timed("mass_estimator")(self._calc_update)
            )
        self.mass_scale_output = self.DeclareStateOutputPort("mass_scale", self._scale)

    def _calc_update(self, context, state):
        window_start, window_end = self._window
        time = context.get_time()
        sums = context.get_discrete_state(self._sums).get_value()
        if window_start <= time < window_end:
            if np.all(self.contact_input.Eval(context) > 0.5):
                state.get_mutable_vector(self._sums).SetFromVector(
                    sums
                    + [
                        float(np.sum(self.foot_forces_input.Eval(context))),
                        float(np.linalg.norm(self.imu_acceleration_input.Eval(context))),
                        1.0,
                    ]
                )
        elif time >= window_end and sums[2] > 0:
            state.get_mutable_vector(self._scale).SetFromVector(
                [
                    mass_scale(
                        sums[0], sums[1], model_mass=self._model_mass, max_deviation=MAX_DEVIATION
                    )
                ]
            )
            state.get_mutable_vector(self._sums).SetFromVector(np.zeros(3))


def mass_scale(
    summed_force: float, summed_acceleration: float, *, model_mass: float, max_deviation: float
) -> float:
    """m_hat / m_model with m_hat = summed_force / summed_acceleration (module docstring),
    clamped to 1 +- max_deviation; 1 when there is no acceleration to divide by."""
    if not summed_acceleration > 0:
        return 1.0
    scale = summed_force / summed_acceleration / model_mass
    return float(np.clip(scale, 1.0 - max_deviation, 1.0 + max_deviation))
