"""The plant contract shared by every simulated robot.

A plant owns its pymunk bodies inside a :class:`pymunk.Space` that the scenario
built. The closed loop (``mobo.simulate``) calls, every control period,
``apply(v, omega)`` and then ``substep(dt)`` for each physics substep; between
periods it reads ``pose()``, ``velocity()`` and ``sensor_pose()``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import pymunk

from mobo.controller import RobotSpec
from mobo.registry import Registry

#: pymunk collision_type of every robot shape (cylinder disc, snake links).
COLLISION_ROBOT = 1
#: pymunk collision_type of every obstacle shape (static or moving).
COLLISION_OBSTACLE = 2


@runtime_checkable
class Plant(Protocol):
    """What the closed loop needs from a simulated robot (SI units, world frame)."""

    #: Limits the controller must use for this plant.
    spec: RobotSpec
    space: pymunk.Space

    def apply(self, v: float, omega: float) -> None:
        """Set the commanded forward speed [m/s] and turn rate [rad/s]."""

    def substep(self, dt: float) -> None:
        """Apply actuator/friction forces for one physics substep of ``dt`` [s] (before space.step)."""

    def pose(self) -> tuple[float, float, float]:
        """Pose (x [m], y [m], heading [rad]) of the controller's reference frame."""

    def velocity(self) -> tuple[float, float]:
        """Measured (v [m/s], omega [rad/s]) of the reference frame (gait-averaged for the snake)."""

    def sensor_pose(self) -> tuple[float, float, float]:
        """Pose of the sensor (the head for the snake) in the world frame."""

    def outline(self) -> list[list[tuple[float, float]]]:
        """Polylines/polygons of the robot body in the world frame, for figures."""

    def clearance(self) -> float:
        """Smallest distance [m] between the robot body and any obstacle shape (negative if overlapping)."""


#: Registry of plant factories: ``PLANTS.get("cylinder")(space, pose, **params) -> Plant``.
PLANTS: Registry = Registry("plant")
