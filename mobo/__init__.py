"""mobo: multi-objective behaviour fusion for robot obstacle avoidance."""

from mobo.controller import Command, Observation, RobotSpec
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
]
