"""The head depth camera (F5): Drake's RgbdSensor rendered by VTK (headless through EGL),
sampled at rate_hz, with a noise and dropout model.

Mounting (the paper's conclusion: its camera does not look under the legs): at the front
of the trunk, pitched down by pitch_down_deg (60), so that its vertical field of view (25
to 95 deg below the trunk's x) covers the ground from under the front hips to about 1 m
ahead of the trunk at the nominal height: the next two footholds of a 0.3 m/s trot (0.15
m apart) and the stairs beyond. Why so steep: climbing, the trunk pitches up by the
stairs' slope (0.46 rad on 15 cm / 30 cm steps); at 45 deg the camera then no longer saw
the tread the front feet were stepping onto (its lowest ray 57 deg below the horizon), and
the map of the next treads came only from far away. Noise: depth sigma =
noise_base + noise_quadratic * z^2 (stereo-like), and each pixel drops out (reads as no
return, +inf) with probability dropout.
"""

import dataclasses
import math

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.common.value import Value
from pydrake.geometry import (
    ClippingRange,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import RandomSource
from pydrake.systems.sensors import CameraInfo, ImageDepth32F, RgbdSensor, RgbdSensorDiscrete

RENDERER = "quad_drake_vtk"


@dataclasses.dataclass
class DepthCameraParams:
    """width, height [px], fov_y_deg: the image. rate_hz: frames per second. mount_xyz [m]:
    camera position in the trunk frame; pitch_down_deg: optical axis below the trunk's x.
    min_depth, max_depth [m]: valid returns. noise_base [m], noise_quadratic [1/m]: depth
    sigma = noise_base + noise_quadratic z^2. dropout: probability of no return."""

    width: int = 64
    height: int = 48
    fov_y_deg: float = 70.0
    rate_hz: float = 10.0
    mount_xyz: list[float] = dataclasses.field(default_factory=lambda: [0.27, 0.0, 0.03])
    pitch_down_deg: float = 60.0
    min_depth: float = 0.1
    max_depth: float = 3.0
    noise_base: float = 0.002
    noise_quadratic: float = 0.003
    dropout: float = 0.02

    def validate(self):
        prefix = "sensors.depth_camera."
        if not (8 <= self.width <= 640 and 8 <= self.height <= 480):
            raise ValueError(f"{prefix}width, height: must be 8-640 x 8-480 px")
        if not 10 <= self.fov_y_deg <= 120:
            raise ValueError(f"{prefix}fov_y_deg: must be in [10, 120]")
        if not 1 <= self.rate_hz <= 60:
            raise ValueError(f"{prefix}rate_hz: must be in [1, 60] Hz")
        if len(self.mount_xyz) != 3:
            raise ValueError(f"{prefix}mount_xyz: must be [x, y, z]")
        if not 0 < self.min_depth < self.max_depth:
            raise ValueError(f"{prefix}min_depth: must be in (0, max_depth)")
        if self.noise_base < 0 or self.noise_quadratic < 0 or not 0 <= self.dropout < 1:
            raise ValueError(f"{prefix}noise_base, noise_quadratic >= 0, dropout in [0, 1)")

    def depth_sigma(self, depth):
        return self.noise_base + self.noise_quadratic * np.asarray(depth) ** 2

    def X_BC(self) -> RigidTransform:
        """Camera pose in the trunk frame B. Drake's camera frame: x right, y down, z along
        the optical axis; here z points forward and pitch_down_deg below the trunk's x."""
        pitch = math.radians(self.pitch_down_deg)
        return RigidTransform(
            RollPitchYaw(-math.pi / 2 - pitch, 0.0, -math.pi / 2),
            np.asarray(self.mount_xyz, dtype=float),
        )

    def camera_info(self) -> CameraInfo:
        return CameraInfo(width=self.width, height=self.height, fov_y=math.radians(self.fov_y_deg))

    def rays_C(self) -> np.ndarray:
        """Per pixel (height x width x 3) the camera-frame point at unit depth."""
        info = self.camera_info()
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        return np.stack(
            [
                (u - info.center_x()) / info.focal_x(),
                (v - info.center_y()) / info.focal_y(),
                np.ones(u.shape),
            ],
            axis=-1,
        )


class DepthNoise(LeafSystem):
    """Adds the noise and dropout model to a rendered depth image.

    .. pydrake_system::

        name: depth_noise
        input_ports:
        - depth_image
        - gaussian
        - uniform
        output_ports:
        - depth_image
    """

    def __init__(self, *, params: DepthCameraParams):
        super().__init__()
        self.set_name("depth_noise")
        self._params = params
        pixels = params.width * params.height
        self.depth_input = self.DeclareAbstractInputPort(
            "depth_image", Value(ImageDepth32F(params.width, params.height))
        )
        self.gaussian_input = self.DeclareVectorInputPort("gaussian", pixels)
        self.uniform_input = self.DeclareVectorInputPort("uniform", pixels)
        self.depth_output = self.DeclareAbstractOutputPort(
            "depth_image",
            lambda: Value(ImageDepth32F(params.width, params.height)),
            self._calc_depth,
        )

    def _calc_depth(self, context, output):
        params = self._params
        depth = np.array(self.depth_input.Eval(context).data, dtype=float).reshape(
            params.height, params.width
        )
        gaussian = self.gaussian_input.Eval(context).reshape(params.height, params.width)
        uniform = self.uniform_input.Eval(context).reshape(params.height, params.width)
        valid = np.isfinite(depth) & (depth >= params.min_depth) & (depth <= params.max_depth)
        noisy = depth + params.depth_sigma(np.where(valid, depth, 0.0)) * gaussian
        noisy = np.where(valid & (uniform >= params.dropout), noisy, np.inf)
        image = output.get_mutable_value()
        image.mutable_data[:, :, 0] = noisy.astype(np.float32)


def add_depth_camera(builder, *, plant, scene_graph, body, params: DepthCameraParams):
    """Adds a VTK renderer, the camera on `body` (rendering at rate_hz) and its noise.
    Returns the DepthNoise system (its depth_image output is the sensor's reading)."""
    if not scene_graph.HasRenderer(RENDERER):
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
    core = RenderCameraCore(
        RENDERER, params.camera_info(), ClippingRange(0.05, 10.0), RigidTransform()
    )
    camera = DepthRenderCamera(core, DepthRange(params.min_depth, params.max_depth))
    sensor = RgbdSensor(
        parent_id=plant.GetBodyFrameIdOrThrow(body.index()),
        X_PB=params.X_BC(),
        depth_camera=camera,
        show_window=False,
    )
    discrete = builder.AddSystem(
        RgbdSensorDiscrete(sensor=sensor, period=1.0 / params.rate_hz, render_label_image=False)
    )
    discrete.set_name("depth_camera")
    builder.Connect(scene_graph.get_query_output_port(), discrete.query_object_input_port())
    noise = builder.AddSystem(DepthNoise(params=params))
    pixels = params.width * params.height
    for name, distribution in (
        ("gaussian", RandomDistribution.kGaussian),
        ("uniform", RandomDistribution.kUniform),
    ):
        source = builder.AddSystem(RandomSource(distribution, pixels, 1.0 / params.rate_hz))
        source.set_name(f"depth_{name}_source")
        builder.Connect(source.get_output_port(), noise.GetInputPort(name))
    builder.Connect(discrete.depth_image_32F_output_port(), noise.depth_input)
    return noise
