"""Foot pressure sensors: each foot's normal contact force, from the plant's contact results.

The A1 has a pressure sensor in each foot; the paper binarises it with a constant
threshold (section 3.4, the contact detector of F4). This model reports the normal
component of the contact force on each foot sphere, plus Gaussian noise, clipped at zero.
"""

import dataclasses

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.timing import timed
from quad_drake.robot.model import Robot


@dataclasses.dataclass
class FootForceParams:
    """noise [N]: standard deviation of each reading."""

    noise: float = 1.0

    def validate(self):
        if self.noise < 0:
            raise ValueError("sensors.foot_force.noise: must be >= 0")


class FootForceSensors(LeafSystem):
    """Normal force on each foot (FR, FL, RR, RL) in newtons (0 for a leg whose sensor is
    in a dropout window).

    .. pydrake_system::

        name: foot_force_sensors
        input_ports:
        - contact_results
        - noise
        output_ports:
        - foot_forces
    """

    def __init__(
        self, *, plant, model_instance, robot: Robot, params: FootForceParams, dropouts=()
    ):
        """dropouts: (legs (4 bool), start [s], end [s]) windows in which those legs'
        sensors read no force (a lost sensor)."""
        super().__init__()
        self.set_name("foot_force_sensors")
        self._params = params
        self._dropouts = list(dropouts)
        self._foot_bodies = [
            plant.GetBodyByName(name, model_instance).index() for name in robot.foot_frame_names
        ]
        self.contact_results_input = self.DeclareAbstractInputPort(
            "contact_results", Value(ContactResults())
        )
        self.noise_input = self.DeclareVectorInputPort("noise", 4)
        self.foot_forces_output = self.DeclareVectorOutputPort(
            "foot_forces", 4, timed("foot_force_sensors")(self._calc_foot_forces)
        )

    def _calc_foot_forces(self, context, output: BasicVector):
        contacts = self.contact_results_input.Eval(context)
        forces = np.zeros(4)
        for index in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(index)
            normal = info.point_pair().nhat_BA_W  # from B towards A
            force_on_B = info.contact_force()
            for leg, body in enumerate(self._foot_bodies):
                if info.bodyB_index() == body:
                    forces[leg] += abs(float(force_on_B @ normal))
                elif info.bodyA_index() == body:
                    forces[leg] += abs(float(force_on_B @ normal))
        noisy = np.maximum(forces + self._params.noise * self.noise_input.Eval(context), 0.0)
        time = context.get_time()
        for legs, start, end in self._dropouts:
            if start <= time < end:
                noisy[legs] = 0.0
        output.SetFromVector(noisy)


def add_foot_force_sensors(
    builder, *, plant, model_instance, robot, params, sample_period, dropouts=()
):
    from pydrake.common import RandomDistribution
    from pydrake.systems.primitives import RandomSource

    sensors = builder.AddSystem(
        FootForceSensors(
            plant=plant,
            model_instance=model_instance,
            robot=robot,
            params=params,
            dropouts=dropouts,
        )
    )
    noise = builder.AddSystem(RandomSource(RandomDistribution.kGaussian, 4, sample_period))
    noise.set_name("foot_force_noise_source")
    builder.Connect(plant.get_contact_results_output_port(), sensors.contact_results_input)
    builder.Connect(noise.get_output_port(), sensors.noise_input)
    return sensors
