"""The terrains a scenario can stand on: !Flat, !Stairs, !Step, !Slope.

Each terrain is a dataclass chosen in the scenario YAML by its tag. It registers itself as
collision and visual geometry on the plant's world body (with the scenario's friction) and
answers `height_at(x, y)`, the terrain height beneath a point, which fall detection, the
success criterion and ground-truth metrics use. Geometry is a set of boxes, so the height
function and the collision geometry are the same numbers.
"""

import dataclasses
import math
import typing

import numpy as np
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import CoulombFriction

GROUND_HALF_EXTENT = 15.0
"""The ground is a 30 m x 30 m slab with its top at z = 0, centred on the world origin."""

_GROUND_THICKNESS = 1.0
_GROUND_COLOR = np.array([0.55, 0.57, 0.6, 1.0])
_STEP_COLOR = np.array([0.72, 0.58, 0.42, 1.0])


class TerrainError(ValueError):
    """Impossible terrain geometry; the message starts with the offending key."""


@dataclasses.dataclass(frozen=True)
class _Block:
    """A box in the world: centre, size and yaw (about z)."""

    center: tuple
    size: tuple
    yaw: float = 0.0
    pitch: float = 0.0


def _register_blocks(plant, blocks, friction: float, prefix: str):
    friction_model = CoulombFriction(friction, friction)
    world = plant.world_body()
    for index, block in enumerate(blocks):
        X_WG = RigidTransform(
            RotationMatrix.MakeZRotation(block.yaw) @ RotationMatrix.MakeYRotation(block.pitch),
            block.center,
        )
        shape = Box(*block.size)
        name = f"{prefix}_{index}"
        plant.RegisterCollisionGeometry(world, X_WG, shape, name, friction_model)
        color = _GROUND_COLOR if index == 0 else _STEP_COLOR
        plant.RegisterVisualGeometry(world, X_WG, shape, name, color)


def _ground_block():
    size = 2 * GROUND_HALF_EXTENT
    return _Block(center=(0.0, 0.0, -_GROUND_THICKNESS / 2), size=(size, size, _GROUND_THICKNESS))


def _require(condition: bool, key: str, message: str):
    if not condition:
        raise TerrainError(f"terrain.{key}: {message}")


@dataclasses.dataclass
class Flat:
    """Level ground at z = 0."""

    def validate(self):
        pass

    def blocks(self):
        return [_ground_block()]

    def height_at(self, x, y):
        return np.zeros(np.broadcast(x, y).shape)

    def add_to_plant(self, plant, friction: float):
        _register_blocks(plant, self.blocks(), friction, "flat")


@dataclasses.dataclass
class Stairs:
    """A straight flight of steps ahead of the robot, then a landing.

    step_height [m]: rise of every step (ignored when step_heights is given).
    step_heights [m]: optional list of individual rises (irregular stairs); its length must
        equal num_steps.
    step_depth [m]: tread depth (ignored when step_depths is given).
    step_depths [m]: optional list of individual treads between successive risers
        (irregular stairs); its length must be num_steps - 1.
    num_steps: number of rises. width [m]: flight width.
    start_x [m]: where the first riser stands, measured along the flight from the world
        origin (the robot starts at the origin facing +x).
    yaw_deg: rotation of the flight about the vertical through (start_x, 0): the approach
        angle.
    landing_depth [m]: depth of the top landing (bottom landing when descending).
    descending: the robot starts on the top landing and walks down.
    """

    step_height: float = 0.15
    step_heights: list[float] = dataclasses.field(default_factory=list)
    step_depth: float = 0.30
    step_depths: list[float] = dataclasses.field(default_factory=list)
    num_steps: int = 5
    width: float = 1.6
    start_x: float = 0.8
    yaw_deg: float = 0.0
    landing_depth: float = 1.5
    descending: bool = False

    def validate(self):
        _require(self.num_steps >= 1, "num_steps", f"must be >= 1, got {self.num_steps}")
        if self.step_heights:
            _require(
                len(self.step_heights) == self.num_steps,
                "step_heights",
                f"has {len(self.step_heights)} rises but num_steps is {self.num_steps}",
            )
        for rise in self.rises():
            _require(
                0.0 < rise <= 0.5,
                "step_heights" if self.step_heights else "step_height",
                f"every rise must be in (0, 0.5] m, got {rise}",
            )
        _require(self.step_depth > 0.0, "step_depth", f"must be > 0, got {self.step_depth}")
        if self.step_depths:
            _require(
                len(self.step_depths) == self.num_steps - 1,
                "step_depths",
                f"has {len(self.step_depths)} treads but num_steps - 1 is {self.num_steps - 1}",
            )
            for depth in self.step_depths:
                _require(
                    0.0 < depth <= 1.0,
                    "step_depths",
                    f"every tread must be in (0, 1] m, got {depth}",
                )
        _require(self.width > 0.0, "width", f"must be > 0, got {self.width}")
        _require(
            self.landing_depth > 0.0, "landing_depth", f"must be > 0, got {self.landing_depth}"
        )
        _require(abs(self.yaw_deg) < 90.0, "yaw_deg", f"must be within +-90, got {self.yaw_deg}")
        far_end = abs(self.start_x) + self.edges_u()[-1] + self.landing_depth
        _require(
            far_end + self.width / 2 < GROUND_HALF_EXTENT,
            "step_depth",
            f"the stairs reach {far_end:.2f} m from the origin, past the "
            f"{GROUND_HALF_EXTENT:.0f} m ground",
        )

    def rises(self):
        return list(self.step_heights) if self.step_heights else [self.step_height] * self.num_steps

    def levels(self):
        """Height of each region along the flight: before the first edge, then after each."""
        climbed = np.concatenate([[0.0], np.cumsum(self.rises())])
        return climbed[-1] - climbed if self.descending else climbed

    def treads(self):
        """The treads between successive risers [m] (num_steps - 1 of them)."""
        if self.step_depths:
            return list(self.step_depths)
        return [self.step_depth] * (self.num_steps - 1)

    def edges_u(self):
        """Positions of the risers along the flight axis, relative to start_x."""
        return np.concatenate([[0.0], np.cumsum(self.treads())])

    @property
    def top_level(self) -> float:
        return float(self.levels().max())

    @property
    def _yaw(self):
        return math.radians(self.yaw_deg)

    def to_stairs_frame(self, x, y):
        """(u, v): along and across the flight, u = 0 at the first riser."""
        c, s = math.cos(self._yaw), math.sin(self._yaw)
        dx = np.asarray(x, dtype=float) - self.start_x
        y = np.asarray(y, dtype=float)
        return c * dx + s * y, -s * dx + c * y

    def height_at(self, x, y):
        u, v = self.to_stairs_frame(x, y)
        levels = self.levels()
        region = np.searchsorted(self.edges_u(), u, side="right")
        height = levels[region]
        last_edge = self.edges_u()[-1]
        inside = np.abs(v) <= self.width / 2
        if self.descending:
            inside &= u >= -self.landing_depth
        else:
            inside &= u < last_edge + self.landing_depth
        return np.where(inside, height, 0.0)

    def blocks(self):
        blocks = [_ground_block()]
        levels = self.levels()
        edges = self.edges_u()
        starts = np.concatenate([[-self.landing_depth], edges])
        ends = np.concatenate([edges, [edges[-1] + self.landing_depth]])
        c, s = math.cos(self._yaw), math.sin(self._yaw)
        for start, end, level in zip(starts, ends, levels):
            if level <= 0.0:
                continue
            u_mid = (start + end) / 2
            center = (self.start_x + c * u_mid, s * u_mid, level / 2)
            blocks.append(
                _Block(center=center, size=(end - start, self.width, level), yaw=self._yaw)
            )
        return blocks

    def add_to_plant(self, plant, friction: float):
        _register_blocks(plant, self.blocks(), friction, "stairs")

    def risers_passed(self, x, y) -> int:
        """How many risers lie behind the point (x, y) along the flight."""
        u, _ = self.to_stairs_frame(x, y)
        return int(np.sum(self.edges_u() < u))

    def past_last_riser(self, x, y, margin: float) -> bool:
        """True when (x, y) is beyond the last riser (the top step's front edge when
        climbing, the bottom one when descending) by `margin` along the flight."""
        u, v = self.to_stairs_frame(x, y)
        return bool(u > self.edges_u()[-1] + margin and abs(v) <= self.width / 2)


@dataclasses.dataclass
class Step:
    """One raised block, e.g. under a single foot (the paper's balance case, section 4.2).

    height [m]; x [m]: near edge; depth [m]: extent along x; width [m]: extent along y;
    y [m]: lateral centre.
    """

    height: float = 0.10
    x: float = 0.5
    depth: float = 0.30
    width: float = 2.0
    y: float = 0.0

    def validate(self):
        _require(0.0 < self.height <= 0.5, "height", f"must be in (0, 0.5] m, got {self.height}")
        _require(self.depth > 0.0, "depth", f"must be > 0, got {self.depth}")
        _require(self.width > 0.0, "width", f"must be > 0, got {self.width}")
        reach = max(abs(self.x), abs(self.x + self.depth)) + abs(self.y) + self.width / 2
        _require(
            reach < GROUND_HALF_EXTENT,
            "x",
            f"the step reaches {reach:.2f} m, past the {GROUND_HALF_EXTENT:.0f} m ground",
        )

    def height_at(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        inside = (x >= self.x) & (x <= self.x + self.depth) & (np.abs(y - self.y) <= self.width / 2)
        return np.where(inside, self.height, 0.0)

    def blocks(self):
        return [
            _ground_block(),
            _Block(
                center=(self.x + self.depth / 2, self.y, self.height / 2),
                size=(self.depth, self.width, self.height),
            ),
        ]

    def add_to_plant(self, plant, friction: float):
        _register_blocks(plant, self.blocks(), friction, "step")


@dataclasses.dataclass
class Slope:
    """A ramp rising along +x at angle_deg from start_x over `length` (horizontal), then a
    plateau `landing_depth` long; `width` across."""

    angle_deg: float = 10.0
    start_x: float = 0.8
    length: float = 2.0
    width: float = 2.0
    landing_depth: float = 1.5

    def validate(self):
        _require(
            0.0 < self.angle_deg < 45.0,
            "angle_deg",
            f"must be in (0, 45) degrees, got {self.angle_deg}",
        )
        _require(self.length > 0.0, "length", f"must be > 0, got {self.length}")
        _require(self.width > 0.0, "width", f"must be > 0, got {self.width}")
        _require(
            self.landing_depth > 0.0, "landing_depth", f"must be > 0, got {self.landing_depth}"
        )
        far_end = abs(self.start_x) + self.length + self.landing_depth
        _require(
            self.width / 2 < GROUND_HALF_EXTENT,
            "width",
            f"must fit on the {2 * GROUND_HALF_EXTENT:.0f} m ground, got {self.width}",
        )
        _require(
            far_end < GROUND_HALF_EXTENT,
            "length",
            f"the slope reaches {far_end:.2f} m, past the {GROUND_HALF_EXTENT:.0f} m ground",
        )

    @property
    def rise(self) -> float:
        return self.length * math.tan(math.radians(self.angle_deg))

    def height_at(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        along = np.clip(x - self.start_x, 0.0, self.length)
        height = along * math.tan(math.radians(self.angle_deg))
        inside = (np.abs(y) <= self.width / 2) & (
            x <= self.start_x + self.length + self.landing_depth
        )
        return np.where(inside, height, 0.0)

    def blocks(self):
        angle = math.radians(self.angle_deg)
        thickness = 0.2
        hypotenuse = self.length / math.cos(angle)
        # Ramp slab: its top face passes through (start_x, 0) and (start_x + length, rise).
        mid = np.array([self.start_x + self.length / 2, 0.0, self.rise / 2])
        normal = np.array([-math.sin(angle), 0.0, math.cos(angle)])
        center = mid - normal * thickness / 2
        ramp = _Block(center=tuple(center), size=(hypotenuse, self.width, thickness), pitch=-angle)
        plateau = _Block(
            center=(self.start_x + self.length + self.landing_depth / 2, 0.0, self.rise / 2),
            size=(self.landing_depth, self.width, self.rise),
        )
        return [_ground_block(), ramp, plateau]

    def add_to_plant(self, plant, friction: float):
        _register_blocks(plant, self.blocks(), friction, "slope")


# (typing.Union: Drake's yaml_load_typed reads the variant's !Tag from it.)
@dataclasses.dataclass
class Rough:
    """Random rough ground: a patch of square cells (cell_size [m] a side) from x_start [m]
    on, length [m] along x and width [m] across y, centred on y = 0, each a box of height
    drawn uniformly in [0, amplitude] [m] from numpy's generator seeded with seed; level
    ground elsewhere."""

    amplitude: float = 0.03
    cell_size: float = 0.2
    seed: int = 0
    x_start: float = 0.5
    length: float = 4.0
    width: float = 1.6

    def validate(self):
        _require(
            0.0 < self.amplitude <= 0.2, "amplitude", f"must be in (0, 0.2] m, got {self.amplitude}"
        )
        _require(
            0.05 <= self.cell_size <= 1.0,
            "cell_size",
            f"must be in [0.05, 1] m, got {self.cell_size}",
        )
        _require(self.length > 0.0, "length", f"must be > 0, got {self.length}")
        _require(self.width > 0.0, "width", f"must be > 0, got {self.width}")
        _require(
            self.length * self.width / self.cell_size**2 <= 2000,
            "cell_size",
            "at most 2000 cells (length x width / cell_size^2)",
        )
        reach = max(abs(self.x_start), abs(self.x_start + self.length)) + self.width / 2
        _require(
            reach < GROUND_HALF_EXTENT,
            "length",
            f"the patch reaches {reach:.2f} m, past the {GROUND_HALF_EXTENT:.0f} m ground",
        )

    def _cells(self) -> tuple[int, int]:
        return (
            max(1, int(round(self.length / self.cell_size))),
            max(1, int(round(self.width / self.cell_size))),
        )

    def heights(self) -> np.ndarray:
        """The cells' heights [m] (along x, across y)."""
        rows, columns = self._cells()
        return np.random.default_rng(self.seed).uniform(0.0, self.amplitude, (rows, columns))

    def height_at(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        rows, columns = self._cells()
        i = np.floor((x - self.x_start) / self.cell_size).astype(int)
        j = np.floor((y + columns * self.cell_size / 2) / self.cell_size).astype(int)
        inside = (i >= 0) & (i < rows) & (j >= 0) & (j < columns)
        heights = self.heights()
        return np.where(inside, heights[np.clip(i, 0, rows - 1), np.clip(j, 0, columns - 1)], 0.0)

    def blocks(self):
        rows, columns = self._cells()
        side = self.cell_size
        blocks = [_ground_block()]
        for (i, j), height in np.ndenumerate(self.heights()):
            center = (self.x_start + (i + 0.5) * side, (j + 0.5 - columns / 2) * side, height / 2)
            blocks.append(_Block(center=center, size=(side, side, height)))
        return blocks

    def add_to_plant(self, plant, friction: float):
        _register_blocks(plant, self.blocks(), friction, "rough")


TerrainVariant = typing.Union[Flat, Stairs, Step, Slope, Rough]  # noqa: UP007
