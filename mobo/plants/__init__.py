"""Simulated robots (pymunk plants), registered by name in :data:`PLANTS`."""

from mobo.plants.base import COLLISION_OBSTACLE, COLLISION_ROBOT, PLANTS, Plant

__all__ = ["COLLISION_OBSTACLE", "COLLISION_ROBOT", "PLANTS", "Plant"]
