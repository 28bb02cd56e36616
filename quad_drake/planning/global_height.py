"""The global height heuristic of paper Fig. 4: on an obstacle of known geometry (a flight
of stairs) the ground under the body is taken to be a straight line along the flight,
fitted by least squares to the obstacle's heights, and the body's height and pitch
references follow that line instead of (only) the local walking plane.

Why: the walking plane is fitted to the *last* contacts, which trail the body by half a
stride, so on stairs it is always half a step low and too flat; the body's front then
meets the next nose with its hips. The line is known ahead of the feet. It is a prior,
not perception: the paper fits it to recorded climbs of a staircase of known geometry.

`GlobalHeightLine` is the line; `fit_global_height_line` fits it to a !Stairs terrain's
heights (the Diagram builder does that when controller.global_height_heuristic is on).
"""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass
class GlobalHeightLine:
    """The ground line z(u) = start_height + slope * clip(u - start_u, 0, end_u - start_u),
    u the distance along the flight (heading yaw_deg in the world's xy plane, from the
    world origin).

    start_u, end_u [m]: where the slope begins and ends along u. start_height [m]: the
    ground height before it. slope [-]: rise over run (negative going down). yaw_deg: the
    flight's heading.
    """

    start_u: float = 0.0
    end_u: float = 1.0
    start_height: float = 0.0
    slope: float = 0.0
    yaw_deg: float = 0.0

    def along(self, xy) -> float:
        """u of a world point (x, y)."""
        yaw = math.radians(self.yaw_deg)
        return math.cos(yaw) * float(xy[0]) + math.sin(yaw) * float(xy[1])

    def height(self, u) -> np.ndarray:
        """Ground height of the line at u (array or scalar)."""
        run = np.clip(np.asarray(u, dtype=float) - self.start_u, 0.0, self.end_u - self.start_u)
        return self.start_height + self.slope * run

    def reference(self, xy, height: float, body_length: float):
        """(z, pitch): world z of a point at `xy` kept `height` above the line along its
        normal, and the pitch (Drake's sign: nose up negative going up) of a body of length
        `body_length` whose ends stand on the line (smooth where the slope starts and
        ends)."""
        u = self.along(xy)
        half = 0.5 * body_length
        rise = float(self.height(u + half) - self.height(u - half))
        angle = math.atan2(rise, body_length)
        z = float(self.height(u)) + height / math.cos(angle)
        return z, -angle


def fit_global_height_line(terrain, *, samples: int = 400) -> GlobalHeightLine:
    """The least-squares line through a !Stairs terrain's heights along its flight, from
    half a tread before the first riser to half a tread past the last (Fig. 4's fit), in
    the terrain's heading."""
    edges = terrain.edges_u()
    depth = float(np.mean(terrain.treads())) if terrain.num_steps > 1 else terrain.step_depth
    u_start, u_end = edges[0] - 0.5 * depth, edges[-1] + 0.5 * depth
    u = np.linspace(u_start, u_end, samples)
    yaw = math.radians(terrain.yaw_deg)
    x = terrain.start_x + math.cos(yaw) * u
    y = math.sin(yaw) * u
    z = terrain.height_at(x, y)
    slope, intercept = np.polyfit(u, z, 1)
    offset = terrain.start_x * math.cos(yaw)  # u of the first riser, from the world origin
    return GlobalHeightLine(
        start_u=float(u_start + offset),
        end_u=float(u_end + offset),
        start_height=float(intercept + slope * u_start),
        slope=float(slope),
        yaw_deg=float(terrain.yaw_deg),
    )
