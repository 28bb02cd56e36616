"""Terrain: the scenario's ground geometry, and (F5) the elevation map built from depth."""

from quad_drake.terrain.terrains import Flat, Slope, Stairs, Step, TerrainVariant

__all__ = ["Flat", "Slope", "Stairs", "Step", "TerrainVariant"]
