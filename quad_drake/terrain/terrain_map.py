"""A robot-centric 2.5D elevation map after Fankhauser et al. 2018 (paper section 3.6), and
the foothold search of section 3.7 (Fig. 7).

The map is a square window of cells (`TerrainMapParams.size` wide, `resolution` per cell)
that moves with the robot in whole cells, each cell holding a height estimate and its
variance (inf: never seen). Per depth frame:

1. the points (world frame, through the *estimated* pose) fall into cells; a cell's
   measurement in a frame is its highest point (a 2.5D map holds the top surface: the
   points of a riser's face below its nose must not pull the tread's height down);
2. each observed cell is then updated by a 1-D Kalman filter, h' = (s_z h + s_h z) /
   (s_h + s_z), s' = s_h s_z / (s_h + s_z), unless the measurement is a Mahalanobis
   outlier, |z - h| / sqrt(s_h + s_z) > mahalanobis_threshold: then the cell keeps its
   height and its variance grows by the squared disagreement (z - h)^2: evidence that
   the cell is uncertain, without trusting a single wild reading, so that a second
   reading like it is fused. (Fankhauser's rule grows it by the reading's own variance;
   at ~1e-6 m^2 that kept cells locked for good at what their first, noisy views had
   said: a tread's first 2-3 cm behind its nose mapped at floor height.);
3. between frames every known cell's variance grows with the estimator's motion
   uncertainty (motion_variance_rate [m^2/s]), so old cells count less than fresh ones.

Layers derived on demand: surface normal (central differences of the height), and
traversability: a cell is steppable when its normal's z-projection is at least
normal_z_threshold (0.98 in the paper) and it lies at least edge_margin from any cell that
is not (keeping feet off step noses). Everything is vectorised numpy.
"""

import dataclasses
import math

import numpy as np

from quad_drake.common.parameters import parameter, validate_fields

GUESSED_VARIANCE = 1.0
"""[m^2] A cell with at least this variance holds a guess, not a measurement (the blind
stair model's map beyond what it knows): the planner keeps its blind swing over it and
the touchdown gate ignores it."""


@dataclasses.dataclass
class TerrainMapParams:
    """size [m]: the map window's side; resolution [m]: a cell's side (YAML key
    controller.terrain_map)."""

    size: float = parameter(2.0, greater_than=0.0, unit="m")
    resolution: float = parameter(0.02, greater_than=0.0, unit="m")

    def validate(self, prefix: str = "controller.terrain_map."):
        validate_fields(self, prefix)
        if not self.resolution < self.size:
            raise ValueError(f"{prefix}resolution: must be in (0, size), got {self.resolution}")
        if self.size / self.resolution > 400:
            raise ValueError(
                f"{prefix}size: at most 400 cells a side, got {self.size / self.resolution:.0f}"
            )

    @property
    def cells(self) -> int:
        return int(round(self.size / self.resolution))


@dataclasses.dataclass(frozen=True)
class MapFilter:
    """The map's fusion and traversability constants (Fankhauser 2018; not configuration).

    mahalanobis_threshold [-]: the outlier gate of a reading. motion_variance_rate [m^2/s]:
    variance growth of known cells per second. min_variance [m^2]: its floor.
    normal_z_threshold: a cell is steppable when its normal's n_z >= this (paper 3.7).
    normal_radius [m]: the normals are the slopes of the heights averaged over this radius
    (a plane fit, as Fankhauser's surface-normal filter: from neighbouring 2 cm cells, 5 mm
    of depth noise alone tilts a flat tread past 0.98). edge_margin [m]: steppable cells
    keep this distance from unsteppable ones.
    """

    mahalanobis_threshold: float = 3.0
    motion_variance_rate: float = 1e-5
    min_variance: float = 1e-8
    normal_z_threshold: float = 0.98
    normal_radius: float = 0.04
    edge_margin: float = 0.02


class ElevationMap:
    """The map's data: height and variance (cells x cells, row i = x, column j = y) and the
    world (x, y) of cell [0, 0]'s centre (a multiple of the resolution)."""

    def __init__(
        self, params: TerrainMapParams, center_xy=(0.0, 0.0), map_filter: MapFilter = MapFilter()
    ):
        self.params = params
        self.filter = map_filter
        n = params.cells
        self.height = np.zeros((n, n))
        self.variance = np.full((n, n), np.inf)
        self.origin = self._origin_for(center_xy)
        self._invalidate()

    def _invalidate(self):
        """Clears the layers derived from height and variance (every update calls it)."""
        self._steppable = None
        self._steppable_cells = None

    # ----- geometry ------------------------------------------------------------------------

    def _origin_for(self, center_xy) -> np.ndarray:
        r, n = self.params.resolution, self.params.cells
        return np.round((np.asarray(center_xy, dtype=float) - 0.5 * (n - 1) * r) / r) * r

    def cell_of(self, xy):
        """Integer cell indices (..., 2) of world points (..., 2) (may be outside)."""
        return np.round(
            (np.asarray(xy, dtype=float) - self.origin) / self.params.resolution
        ).astype(int)

    def cell_centers(self) -> np.ndarray:
        """World (x, y) of every cell's centre (cells x cells x 2)."""
        n, r = self.params.cells, self.params.resolution
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        return self.origin + r * np.stack([i, j], axis=-1)

    def known(self) -> np.ndarray:
        return np.isfinite(self.variance)

    def guessed_at(self, xy) -> np.ndarray:
        """Whether the cells at world points (..., 2) hold a guess (variance at least
        GUESSED_VARIANCE; false where unknown or outside)."""
        cells = self.cell_of(xy)
        n = self.params.cells
        inside = np.all((cells >= 0) & (cells < n), axis=-1)
        i = np.clip(cells[..., 0], 0, n - 1)
        j = np.clip(cells[..., 1], 0, n - 1)
        variance = self.variance[i, j]
        return inside & np.isfinite(variance) & (variance >= GUESSED_VARIANCE)

    # ----- updates -------------------------------------------------------------------------

    def recenter(self, center_xy):
        """Moves the window (in whole cells) so that center_xy is in its middle; cells that
        leave are forgotten, cells that enter are unknown."""
        origin = self._origin_for(center_xy)
        shift = np.round((origin - self.origin) / self.params.resolution).astype(int)
        if not shift.any():
            return
        n = self.params.cells
        height = np.zeros((n, n))
        variance = np.full((n, n), np.inf)
        src = [slice(max(s, 0), n + min(s, 0)) for s in shift]
        dst = [slice(max(-s, 0), n + min(-s, 0)) for s in shift]
        if all(a.stop > a.start for a in src):
            height[dst[0], dst[1]] = self.height[src[0], src[1]]
            variance[dst[0], dst[1]] = self.variance[src[0], src[1]]
        self.height, self.variance, self.origin = height, variance, origin
        self._invalidate()

    def grow_variance(self, seconds: float):
        """Motion update: known cells lose certainty at motion_variance_rate."""
        self.variance = self.variance + self.filter.motion_variance_rate * max(seconds, 0.0)
        self._invalidate()

    def fuse(self, points_W, point_variances) -> dict:
        """Fuses world points (N x 3) with their height variances (N) [m^2]; returns counts
        {points, cells, outliers}."""
        points = np.asarray(points_W, dtype=float).reshape(-1, 3)
        variances = np.broadcast_to(np.asarray(point_variances, dtype=float), points.shape[:1])
        finite = np.all(np.isfinite(points), axis=1) & np.isfinite(variances) & (variances > 0)
        points, variances = points[finite], variances[finite]
        n = self.params.cells
        cells = self.cell_of(points[:, :2])
        inside = np.all((cells >= 0) & (cells < n), axis=1)
        points, variances, cells = points[inside], variances[inside], cells[inside]
        if not len(points):
            return {"points": 0, "cells": 0, "outliers": 0}
        flat = cells[:, 0] * n + cells[:, 1]
        # One frame's measurement of a cell: its highest point (the map holds the top
        # surface; a riser's face below its nose is not the tread's height).
        order = np.lexsort((points[:, 2], flat))
        flat_sorted = flat[order]
        last = np.append(flat_sorted[1:] != flat_sorted[:-1], True)
        observed = np.zeros(n * n, dtype=bool)
        observed[flat_sorted[last]] = True
        z = np.zeros(n * n)
        z[flat_sorted[last]] = points[order[last], 2]
        s_z = np.full(n * n, np.inf)
        s_z[flat_sorted[last]] = variances[order[last]]

        height = self.height.reshape(-1)
        variance = self.variance.reshape(-1)
        new = observed & ~np.isfinite(variance)
        old = observed & np.isfinite(variance)
        distance = np.zeros(n * n)
        distance[old] = np.abs(z[old] - height[old]) / np.sqrt(variance[old] + s_z[old])
        outlier = old & (distance > self.filter.mahalanobis_threshold)
        update = old & ~outlier
        height[new], variance[new] = z[new], s_z[new]
        s_h = variance[update]
        height[update] = (s_z[update] * height[update] + s_h * z[update]) / (s_h + s_z[update])
        variance[update] = s_h * s_z[update] / (s_h + s_z[update])
        # Rejected: the height stays, the variance widens to the disagreement (step 2).
        variance[outlier] += (z[outlier] - height[outlier]) ** 2
        np.maximum(variance, self.filter.min_variance, out=variance)
        self.height = height.reshape(n, n)
        self.variance = variance.reshape(n, n)
        self._invalidate()
        return {
            "points": int(len(points)),
            "cells": int(observed.sum()),
            "outliers": int(outlier.sum()),
        }

    # ----- layers --------------------------------------------------------------------------

    def normals(self) -> np.ndarray:
        """Unit surface normals (cells x cells x 3): central differences, k cells apart, of
        the heights averaged over the known cells of a box 2 floor(k / 2) + 1 cells wide
        (k = normal_radius / resolution, at least 1; no averaging for k = 1); NaN where the
        cell is unknown or a side of its difference has no known cell."""
        known = self.known()
        h = np.where(known, self.height, np.nan)
        r = self.params.resolution
        k = max(1, int(round(self.filter.normal_radius / r)))
        if k > 1:
            # An unknown cell's box mean still serves its neighbours' differences.
            h = _box_mean(np.where(known, self.height, 0.0), known, k // 2)
        dhdx = np.full_like(h, np.nan)
        dhdy = np.full_like(h, np.nan)
        dhdx[k:-k, :] = (h[2 * k :, :] - h[: -2 * k, :]) / (2 * k * r)
        dhdy[:, k:-k] = (h[:, 2 * k :] - h[:, : -2 * k]) / (2 * k * r)
        normal = np.stack([-dhdx, -dhdy, np.ones_like(h)], axis=-1)
        normal[~known] = np.nan
        return normal / np.linalg.norm(normal, axis=-1, keepdims=True)

    def steppable_layer(self) -> np.ndarray:
        """steppable(), computed once per map update (the planner asks at 500 Hz)."""
        if self._steppable is None:
            self._steppable = self.steppable()
        return self._steppable

    def steppable_cells(self):
        """(xy K x 2, height K) of the steppable cells, computed once per map update."""
        if self._steppable_cells is None:
            layer = self.steppable_layer()
            self._steppable_cells = (self.cell_centers()[layer], self.height[layer])
        return self._steppable_cells

    def steppable(self) -> np.ndarray:
        """Traversability (cells x cells, bool): known, flat enough (n_z >= threshold) and at
        least edge_margin from every cell that is known but not flat enough."""
        normal_z = self.normals()[..., 2]
        flat = np.isfinite(normal_z) & (normal_z >= self.filter.normal_z_threshold)
        steep = np.isfinite(normal_z) & ~flat
        margin = int(math.ceil(self.filter.edge_margin / self.params.resolution - 1e-9))
        if margin > 0 and steep.any():
            near = steep.copy()
            for di in range(-margin, margin + 1):
                for dj in range(-margin, margin + 1):
                    if di * di + dj * dj > margin * margin:
                        continue
                    near |= np.roll(np.roll(steep, di, axis=0), dj, axis=1)
            flat &= ~near
        return flat

    def height_at(self, xy) -> np.ndarray:
        """Height at world points (..., 2); NaN where unknown or outside."""
        cells = self.cell_of(xy)
        n = self.params.cells
        inside = np.all((cells >= 0) & (cells < n), axis=-1)
        i = np.clip(cells[..., 0], 0, n - 1)
        j = np.clip(cells[..., 1], 0, n - 1)
        value = np.where(self.known()[i, j], self.height[i, j], np.nan)
        return np.where(inside, value, np.nan)


def highest_near(terrain, xy, radius: float) -> float:
    """The highest known height within radius of a world point (x, y) (NaN if none): what a
    foot of that radius set down there stands on (at a step edge, the tread, not the cell's
    blend of tread and riser)."""
    r = terrain.params.resolution
    k = int(math.ceil(radius / r))
    offsets = r * np.stack(
        np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij"), axis=-1
    ).reshape(-1, 2)
    offsets = offsets[np.hypot(offsets[:, 0], offsets[:, 1]) <= radius + 1e-9]
    heights = terrain.height_at(np.asarray(xy, dtype=float) + offsets)
    return float(np.max(heights)) if np.isfinite(heights).any() else math.nan


def _box_mean(values, weights, half):
    """Mean of values over the (2 half + 1)^2 window around each cell, counting only cells
    with weight (NaN where the window holds none); summed-area tables, no Python loop over
    cells."""

    def window_sum(a):
        padded = np.pad(a, half + 1)[:-1, :-1]  # half + 1 zeros before, half after
        table = padded.cumsum(0).cumsum(1)
        w = 2 * half + 1
        return table[w:, w:] - table[:-w, w:] - table[w:, :-w] + table[:-w, :-w]

    weights = weights.astype(float)
    count = window_sum(weights)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, window_sum(values * weights) / count, np.nan)


def nearest_steppable(candidates_xy, xy, radius: float):
    """Index of the candidate (steppable cell centre, K x 2 world xy) nearest to xy within
    `radius` (Fig. 7's outward spiral search: cells in order of distance, the first
    steppable one), or None."""
    offsets = np.asarray(candidates_xy, dtype=float).reshape(-1, 2) - np.asarray(xy, dtype=float)
    distance = np.hypot(offsets[:, 0], offsets[:, 1])
    if not distance.size or distance.min() > radius:
        return None
    return int(np.argmin(distance))
