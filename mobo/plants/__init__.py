"""Simulated robots (pymunk plants), registered by name in :data:`PLANTS`."""

from mobo.plants.base import COLLISION_OBSTACLE, COLLISION_ROBOT, PLANTS, Plant
from mobo.plants.cylinder import CylinderPlant
from mobo.plants.gait import SHIPPED, GaitModel, calibrate
from mobo.plants.snake import SnakePlant

__all__ = [
    "COLLISION_OBSTACLE",
    "COLLISION_ROBOT",
    "PLANTS",
    "SHIPPED",
    "CylinderPlant",
    "GaitModel",
    "Plant",
    "SnakePlant",
    "calibrate",
]
