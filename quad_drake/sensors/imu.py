"""The trunk IMU: Drake's Accelerometer and Gyroscope plus the A1's orientation estimate.

The A1's IMU reports specific force, angular rate and an on-board attitude estimate
(quaternion). `ImuNoise` adds zero-mean Gaussian noise (from a seeded RandomSource) and a
constant gyro bias to the ideal Drake sensors, and perturbs the true orientation by a small
rotation for the attitude output. Defaults are of the order of a MEMS IMU at 500 Hz
(BMI088-class: accelerometer ~0.05 m/s^2, gyroscope ~0.005 rad/s rms), attitude ~0.003 rad.
"""

import dataclasses

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.time_windows import within
from quad_drake.common.timing import timed

NOISE_CHANNELS = 9  # accelerometer (3), gyroscope (3), attitude (3)


@dataclasses.dataclass
class ImuParams:
    """Standard deviations: accelerometer_noise [m/s^2], gyroscope_noise [rad/s],
    attitude_noise [rad]; constant offsets gyroscope_bias [rad/s] and accelerometer_bias
    [m/s^2] per axis (the attitude estimate's yaw drifts at the gyroscope's z bias: gravity
    corrects roll and pitch, nothing corrects yaw); sample_period [s]."""

    accelerometer_noise: float = 0.05
    gyroscope_noise: float = 0.005
    gyroscope_bias: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    accelerometer_bias: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    attitude_noise: float = 0.003
    sample_period: float = 0.002

    def validate(self):
        for key in ("accelerometer_noise", "gyroscope_noise", "attitude_noise"):
            if getattr(self, key) < 0:
                raise ValueError(f"sensors.imu.{key}: must be >= 0")
        for key in ("gyroscope_bias", "accelerometer_bias"):
            if len(getattr(self, key)) != 3:
                raise ValueError(f"sensors.imu.{key}: needs 3 values")
        if self.sample_period <= 0:
            raise ValueError("sensors.imu.sample_period: must be > 0")


class ImuNoise(LeafSystem):
    """Adds the IMU's noise to ideal measurements and forms the attitude output.

    .. pydrake_system::

        name: imu
        input_ports:
        - ideal_acceleration
        - ideal_angular_velocity
        - plant_state
        - noise
        output_ports:
        - orientation
        - angular_velocity
        - acceleration

    orientation: quaternion wxyz of the base in world (4); angular_velocity: gyro, base
    frame (3); acceleration: specific force a - g in the base frame (3; +9.81 z at rest).
    In a dropout window all three hold their last readings from before it.
    noise: 9 standard-normal samples (RandomSource).
    """

    def __init__(self, *, index_maps, params: ImuParams, dropouts=()):
        """dropouts: (start [s], end [s]) windows in which the IMU's outputs hold the last
        readings it gave before the window (a lost sensor); each reading is latched every
        sample_period outside them."""
        super().__init__()
        self.set_name("imu")
        self._index_maps = index_maps
        self._params = params
        self._dropouts = list(dropouts)
        self.ideal_acceleration_input = self.DeclareVectorInputPort("ideal_acceleration", 3)
        self.ideal_angular_velocity_input = self.DeclareVectorInputPort("ideal_angular_velocity", 3)
        self.plant_state_input = self.DeclareVectorInputPort(
            "plant_state", index_maps.nq + index_maps.nv
        )
        self.noise_input = self.DeclareVectorInputPort("noise", NOISE_CHANNELS)
        self.orientation_output = self.DeclareVectorOutputPort(
            "orientation", 4, timed("imu")(self._calc_orientation)
        )
        self.angular_velocity_output = self.DeclareVectorOutputPort(
            "angular_velocity", 3, self._calc_angular_velocity
        )
        self.acceleration_output = self.DeclareVectorOutputPort(
            "acceleration", 3, self._calc_acceleration
        )
        if self._dropouts:
            # The last readings before a dropout: orientation (4), gyro (3), accel (3).
            self._held = self.DeclareDiscreteState(np.array([1.0] + [0.0] * 9))
            self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period, 0.0, self._calc_latch)

    def _lost(self, context) -> bool:
        return within(self._dropouts, context.get_time())

    def _calc_latch(self, context, discrete_state):
        if self._lost(context):
            return
        discrete_state.get_mutable_vector(self._held).SetFromVector(
            np.concatenate(
                [
                    self._orientation(context),
                    self._angular_velocity(context),
                    self._acceleration(context),
                ]
            )
        )

    def _reading(self, context, live, held: slice) -> np.ndarray:
        if self._dropouts and self._lost(context):
            return context.get_discrete_state(self._held).get_value()[held]
        return live(context)

    def _calc_orientation(self, context, output: BasicVector):
        output.SetFromVector(self._reading(context, self._orientation, slice(0, 4)))

    def _calc_angular_velocity(self, context, output: BasicVector):
        output.SetFromVector(self._reading(context, self._angular_velocity, slice(4, 7)))

    def _calc_acceleration(self, context, output: BasicVector):
        output.SetFromVector(self._reading(context, self._acceleration, slice(7, 10)))

    def _orientation(self, context) -> np.ndarray:
        x = self.plant_state_input.Eval(context)
        quaternion_wxyz, _ = self._index_maps.base_pose(x[: self._index_maps.nq])
        R_WB = RotationMatrix(Quaternion(quaternion_wxyz / np.linalg.norm(quaternion_wxyz)))
        error = self._params.attitude_noise * self.noise_input.Eval(context)[6:9]
        yaw_drift = self._params.gyroscope_bias[2] * context.get_time()
        R_measured = (
            RotationMatrix.MakeZRotation(yaw_drift) @ R_WB @ RotationMatrix(RollPitchYaw(error))
        )
        return R_measured.ToQuaternion().wxyz()

    def _angular_velocity(self, context) -> np.ndarray:
        noise = self.noise_input.Eval(context)[3:6]
        return (
            self.ideal_angular_velocity_input.Eval(context)
            + np.asarray(self._params.gyroscope_bias)
            + self._params.gyroscope_noise * noise
        )

    def _acceleration(self, context) -> np.ndarray:
        noise = self.noise_input.Eval(context)[0:3]
        return (
            self.ideal_acceleration_input.Eval(context)
            + np.asarray(self._params.accelerometer_bias)
            + self._params.accelerometer_noise * noise
        )


def add_imu(builder, *, plant, robot, index_maps, params: ImuParams, dropouts=()):
    """Adds Drake's Accelerometer and Gyroscope on the trunk, a RandomSource and ImuNoise;
    returns the ImuNoise system (its outputs are the IMU's)."""
    from pydrake.common import RandomDistribution
    from pydrake.systems.primitives import RandomSource
    from pydrake.systems.sensors import Accelerometer, Gyroscope

    body = plant.GetBodyByName(robot.trunk_body_name)
    X_BS = RigidTransform()  # the URDF's imu_link is at the trunk origin, axes aligned
    accelerometer = builder.AddSystem(
        Accelerometer(body, X_BS, plant.gravity_field().gravity_vector())
    )
    accelerometer.set_name("accelerometer")
    gyroscope = builder.AddSystem(Gyroscope(body, X_BS))
    gyroscope.set_name("gyroscope")
    for sensor in (accelerometer, gyroscope):
        builder.Connect(plant.get_body_poses_output_port(), sensor.get_body_poses_input_port())
        builder.Connect(
            plant.get_body_spatial_velocities_output_port(), sensor.get_body_velocities_input_port()
        )
    builder.Connect(
        plant.get_body_spatial_accelerations_output_port(),
        accelerometer.get_body_accelerations_input_port(),
    )
    noise = builder.AddSystem(
        RandomSource(RandomDistribution.kGaussian, NOISE_CHANNELS, params.sample_period)
    )
    noise.set_name("imu_noise_source")
    imu = builder.AddSystem(ImuNoise(index_maps=index_maps, params=params, dropouts=dropouts))
    builder.Connect(accelerometer.get_measurement_output_port(), imu.ideal_acceleration_input)
    builder.Connect(gyroscope.get_measurement_output_port(), imu.ideal_angular_velocity_input)
    builder.Connect(plant.get_state_output_port(), imu.plant_state_input)
    builder.Connect(noise.get_output_port(), imu.noise_input)
    return imu
