"""Simulated robots (pymunk plants), registered by name in :data:`PLANTS`."""

from mobo.plants.base import COLLISION_OBSTACLE, COLLISION_ROBOT, PLANTS, Plant
from mobo.plants.cylinder import CylinderPlant

__all__ = ["COLLISION_OBSTACLE", "COLLISION_ROBOT", "PLANTS", "CylinderPlant", "Plant"]
