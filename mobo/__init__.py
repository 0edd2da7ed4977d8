"""mobo: multi-objective behaviour fusion for robot obstacle avoidance."""

from mobo.controller import Command, Controller, Observation, RobotSpec
from mobo.geometry import arc_distance
from mobo.exceptions import (
    ConfigError,
    MissingDependency,
    MoboError,
    ScenarioError,
    SolverError,
    SolverNotFound,
    UnknownNameError,
)

__version__ = "0.1.0"

__all__ = [
    "Command",
    "Controller",
    "ConfigError",
    "MissingDependency",
    "MoboError",
    "Observation",
    "RobotSpec",
    "ScenarioError",
    "SolverError",
    "SolverNotFound",
    "UnknownNameError",
    "__version__",
    "arc_distance",
]
